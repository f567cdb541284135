#include "tools/pcnl-register/points_cmd.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>

#include "src/reg/paired_point.hpp"
#include "src/reg/registration_limits.hpp"
#include "tools/common/plot.hpp"
#include "tools/pcnl-register/csv_input.hpp"
#include "tools/pcnl-register/report.hpp"

namespace pcnl::register_tool {

namespace {

using reg::Vec3;

constexpr const char* kTool = "pcnl-register";
constexpr double kNone = std::numeric_limits<double>::quiet_NaN();  ///< written as null
constexpr double kMm = 1e-3;

/// The fiducials of both files paired by name, in the image file's order.
struct Pairing {
  std::vector<std::string> names;  ///< owns the texts reg::Names views
  reg::FiducialSet set;
};

Pairing pair_by_name(const std::vector<NamedPoint>& image, const std::string& image_file, const std::vector<NamedPoint>& robot,
                     const std::string& robot_file) {
  std::map<std::string, const NamedPoint*> by_name;
  for (const NamedPoint& p : robot) by_name[p.name] = &p;
  for (const NamedPoint& p : robot) {
    const bool in_image = std::any_of(image.begin(), image.end(), [&](const NamedPoint& q) { return q.name == p.name; });
    if (!in_image) {
      throw InputError(robot_file + ":" + std::to_string(p.line) + ":1: fiducial \"" + p.name + "\" is not in " + image_file +
                       " (expected the same names in both files)");
    }
  }
  Pairing out;
  const auto n = static_cast<Eigen::Index>(image.size());
  out.set.image.resize(3, n);
  out.set.robot.resize(3, n);
  out.names.reserve(image.size());
  for (std::size_t k = 0; k < image.size(); ++k) {
    const NamedPoint& p = image[k];
    const auto it = by_name.find(p.name);
    if (it == by_name.end()) {
      throw InputError(image_file + ":" + std::to_string(p.line) + ":1: fiducial \"" + p.name + "\" is not in " + robot_file +
                       " (expected the same names in both files)");
    }
    const auto c = static_cast<Eigen::Index>(k);
    out.set.image.col(c) = Vec3(p.mm[0], p.mm[1], p.mm[2]) * kMm;
    out.set.robot.col(c) = Vec3(it->second->mm[0], it->second->mm[1], it->second->mm[2]) * kMm;
    out.names.push_back(p.name);
  }
  for (std::size_t k = 0; k < out.names.size(); ++k) out.set.names[k] = out.names[k];
  return out;
}

}  // namespace

Figures figures(const reg::PairedPointResult& r, const reg::FiducialSet& f, double fle, const std::optional<Vec3>& target) {
  Figures g;
  g.fle = fle;
  g.has_target = target.has_value();
  const reg::FiducialGeometry geo = reg::fiducial_geometry(f.image);
  g.target = target ? *target : geo.centroid;
  g.tre = reg::predicted_tre(geo, g.target, fle);
  for (int k = 0; k < f.size(); ++k) {
    const double t = reg::predicted_tre(geo, f.image.col(k), r.fle);
    g.fre_expected.push_back(std::sqrt(std::max(0.0, r.fle * r.fle - t * t)));
  }
  return g;
}

namespace {

std::string name_or_null(const reg::FiducialSet& f, int k) {
  if (k < 0) return "null";
  return Json::quote(std::string(f.names[static_cast<std::size_t>(k)]));
}

std::string per_fiducial(const reg::FiducialSet& f, const double* v, bool ok) {
  if (!ok) return "null";
  Json o;
  for (int k = 0; k < f.size(); ++k) o.num(std::string(f.names[static_cast<std::size_t>(k)]), v[k] * 1e3);
  return o.text();
}

const char* status_text(const reg::PairedPointResult& r) { return r.status == reg::RegStatus::refused ? "refused" : "accepted"; }

bool configuration_remark(const reg::PairedPointResult& r) {
  using C = reg::RegCheck;
  return r.check == C::too_few || r.check == C::duplicate || r.check == C::too_small || r.check == C::collinear ||
         r.check == C::coplanar || r.check == C::predicted_tre;
}

}  // namespace

Verdict verdict(const reg::PairedPointResult& r) {
  Verdict v;
  v.accepted = r.status != reg::RegStatus::refused;
  if (r.status == reg::RegStatus::refused) v.reason = r.reason.data();
  if (r.status == reg::RegStatus::warning) v.warning = r.reason.data();
  return v;
}

Json points_json(const reg::PairedPointResult& r, const reg::FiducialSet& f, const Figures& g, const Verdict& v) {
  const bool fit = r.fitted;
  Json j;
  j.str("status", v.accepted ? "accepted" : "refused");
  j.raw("reason", v.accepted ? "null" : Json::quote(v.reason));
  j.raw("warning", v.warning.empty() ? "null" : Json::quote(v.warning));
  j.str("check", reg::reg_check_name(r.check)).integer("fiducials", r.n);
  if (fit) {
    std::vector<std::string> rows;
    for (int i = 0; i < 3; ++i) {
      const auto row = r.base_from_image.rotation.row(i);
      rows.push_back(Json::array({row(0), row(1), row(2)}));
    }
    j.raw("rotation", Json::list(rows)).raw("translation_mm", Json::mm3(r.base_from_image.translation));
  } else {
    j.null("rotation").null("translation_mm");
  }
  j.str("transform", "robot = rotation·image + translation (image coordinates as in the file, mm)");
  j.num("fre_rms_mm", fit ? r.fre_rms * 1e3 : kNone).num("fre_max_mm", fit ? r.fre_max * 1e3 : kNone);
  j.raw("fre_mm", per_fiducial(f, r.fre_point.data(), fit));
  j.raw("fre_expected_mm", per_fiducial(f, g.fre_expected.data(), fit));
  j.raw("loo_mm", per_fiducial(f, r.loo.error.data(), r.loo.ran));
  j.raw("loo_expected_mm", per_fiducial(f, r.loo.expected.data(), r.loo.ran));
  j.raw("outlier", name_or_null(f, r.outlier)).raw("outlier_other", name_or_null(f, r.outlier_other));
  j.num("fle_mm", g.fle * 1e3).num("fle_estimated_mm", fit ? r.fle_estimated * 1e3 : kNone);
  j.num("tre_expected_mm", g.tre * 1e3);
  j.raw("tre_target_mm", Json::mm3(g.target)).str("tre_at", g.has_target ? "target" : "centroid");
  j.num("tre_centroid_mm", reg::predicted_tre(r.geometry, r.geometry.centroid, g.fle) * 1e3);
  j.boolean("coplanar", r.coplanar);
  const Vec3 l = r.geometry.lambda.cwiseMax(0.0).cwiseSqrt();
  j.raw("principal_spread_mm", Json::mm3(l));  // √λ: RMS extent along the principal axes
  j.raw("advice", configuration_remark(r) ? Json::quote(reg::kLayoutAdvice) : "null");
  return j;
}

void print_points_text(const reg::PairedPointResult& r, const reg::FiducialSet& f, const Figures& g, const std::string& title) {
  std::printf("%s\n", title.c_str());
  std::printf("  status        %s\n",
              r.status == reg::RegStatus::refused ? ("REFUSED: " + std::string(r.reason.data())).c_str() : "accepted");
  if (r.status == reg::RegStatus::warning) std::printf("  warning       %s\n", r.reason.data());
  if (configuration_remark(r)) std::printf("  advice        %s\n", reg::kLayoutAdvice);
  if (r.fitted) {
    const auto& R = r.base_from_image.rotation;
    const Vec3& t = r.base_from_image.translation;
    std::printf("  robot = R·image + t\n");
    for (int i = 0; i < 3; ++i) {
      std::printf("    R  [% .9f % .9f % .9f]%s\n", R(i, 0), R(i, 1), R(i, 2),
                  i == 1 ? ("    t " + mm3(t.x(), t.y(), t.z())).c_str() : "");
    }
    std::printf("  FRE           %s mm RMS, max %s mm; FLE estimated %s mm (the prediction uses %s)\n", mm(r.fre_rms).c_str(),
                mm(r.fre_max).c_str(), mm(r.fle_estimated).c_str(), mm(r.fle).c_str());
  }
  const std::string centroid =
      g.has_target ? "; " + mm(reg::predicted_tre(r.geometry, r.geometry.centroid, g.fle)) + " mm at the centroid" : "";
  std::printf("  expected TRE  %s mm at the %s %s (image frame) for FLE %s mm%s\n", mm(g.tre).c_str(),
              g.has_target ? "target" : "centroid", mm3(g.target.x(), g.target.y(), g.target.z(), 1).c_str(), mm(g.fle).c_str(),
              centroid.c_str());
  if (!r.fitted) return;
  std::printf("\n  %-16s %12s %12s %14s %16s\n", "fiducial", "residual mm", "expected mm", "leave-one-out", "loo expected mm");
  for (int k = 0; k < f.size(); ++k) {
    const auto i = static_cast<std::size_t>(k);
    const std::string loo = r.loo.ran ? mm(r.loo.error[i]) : "-", exp = r.loo.ran ? mm(r.loo.expected[i]) : "-";
    std::printf("  %-16s %12.3f %12.3f %14s %16s%s\n", std::string(f.names[i]).c_str(), r.fre_point[i] * 1e3,
                g.fre_expected[i] * 1e3, loo.c_str(), exp.c_str(), k == r.outlier ? "  <- outlier" : "");
  }
}

namespace {

/// The predicted TRE over two orthogonal planes through the target (x–y and x–z of the image
/// frame), the fiducials and the per-fiducial figures, then the script.
int plot(const reg::PairedPointResult& r, const reg::FiducialSet& f, const Figures& g, const reg::RegistrationLimits& lim,
         const std::string& dir) {
  cli::Plot p(kTool, "tools/pcnl-register/plot_register.py");
  if (!p.available()) return 2;
  {
    std::ofstream o(p.data_file("fiducials.csv"));
    o << "name,x_mm,y_mm,z_mm,fre_mm,fre_expected_mm,loo_mm,loo_expected_mm\n";
    for (int k = 0; k < f.size(); ++k) {
      const auto i = static_cast<std::size_t>(k);
      const Vec3 x = f.image.col(k);
      o << f.names[i] << ',' << cli::num(x.x() * 1e3) << ',' << cli::num(x.y() * 1e3) << ',' << cli::num(x.z() * 1e3) << ','
        << (r.fitted ? cli::num(r.fre_point[i] * 1e3) : "") << ',' << (r.fitted ? cli::num(g.fre_expected[i] * 1e3) : "") << ','
        << (r.loo.ran ? cli::num(r.loo.error[i] * 1e3) : "") << ',' << (r.loo.ran ? cli::num(r.loo.expected[i] * 1e3) : "")
        << '\n';
    }
    std::ofstream s(p.data_file("points_summary.csv"));
    s << "target,x_mm,y_mm,z_mm,tre_mm,fle_mm,max_fre_point_mm,loo_factor,loo_min_mm,max_tre_mm,status\n"
      << (g.has_target ? "target" : "centroid") << ',' << cli::num(g.target.x() * 1e3) << ',' << cli::num(g.target.y() * 1e3)
      << ',' << cli::num(g.target.z() * 1e3) << ',' << cli::num(g.tre * 1e3) << ',' << cli::num(g.fle * 1e3) << ','
      << cli::num(lim.max_fre_point * 1e3) << ',' << cli::num(lim.loo_factor) << ',' << cli::num(lim.loo_min * 1e3) << ','
      << cli::num(lim.max_predicted_tre * 1e3) << ',' << status_text(r) << '\n';
    // The planes span the fiducials and the target with a margin.
    Vec3 lo = g.target, hi = g.target;
    for (int k = 0; k < f.size(); ++k) lo = lo.cwiseMin(f.image.col(k)), hi = hi.cwiseMax(f.image.col(k));
    const Vec3 pad = 0.25 * (hi - lo) + Vec3::Constant(10 * kMm);
    lo -= pad, hi += pad;
    std::ofstream m(p.data_file("tre_map.csv"));
    m << "plane,a_mm,b_mm,tre_mm\n";
    constexpr int kCells = 60;
    const int planes[2][2] = {{0, 1}, {0, 2}};
    for (int pl = 0; pl < 2; ++pl) {
      const int a = planes[pl][0], b = planes[pl][1];
      for (int i = 0; i <= kCells; ++i) {
        for (int k = 0; k <= kCells; ++k) {
          Vec3 q = g.target;
          q[a] = lo[a] + (hi[a] - lo[a]) * i / kCells;
          q[b] = lo[b] + (hi[b] - lo[b]) * k / kCells;
          m << (pl == 0 ? "xy" : "xz") << ',' << cli::num(q[a] * 1e3) << ',' << cli::num(q[b] * 1e3) << ','
            << cli::num(reg::predicted_tre(r.geometry, q, g.fle) * 1e3) << '\n';
        }
      }
    }
  }
  if (p.run({"points", p.data_dir(), dir}) != cli::Plot::Outcome::drawn) return 2;
  std::fprintf(stderr, "%s: wrote %s/fiducials.png and %s/tre_map.png\n", kTool, dir.c_str(), dir.c_str());
  return 0;
}

}  // namespace

int points_cmd(const cli::Args& a) {
  const auto image_file = a.value("image"), robot_file = a.value("robot");
  if (!image_file || !robot_file) throw cli::UsageError("points: expected --image FILE and --robot FILE");
  std::optional<Vec3> target;
  if (a.value("target")) {
    const std::vector<double> t = a.quantities("target", 3, cli::Dim::length, {-2.0, 2.0}, "x,y,z");
    target = Vec3(t[0], t[1], t[2]);
  }
  // The arguments first (a bad one is named before any file is looked for), then the config.
  const double fle = a.quantity_or("fle-mm", cli::Dim::length, -1.0, {0.0, 10 * kMm});
  reg::RegistrationLimits lim = reg::load_registration_limits(cli::config_file(kTool, a, "config", "registration.toml"));
  if (fle >= 0.0) lim.fle_assumed = fle;
  const std::vector<NamedPoint> image = read_points(*image_file, reg::kMaxFiducials);
  const std::vector<NamedPoint> robot = read_points(*robot_file, reg::kMaxFiducials);
  const Pairing pairs = pair_by_name(image, *image_file, robot, *robot_file);
  const std::string dir = plot_dir(a);  // made once the input has been read
  reg::TargetSet targets;
  targets.points.resize(3, target ? 1 : 0);
  if (target) targets.points.col(0) = *target, targets.names[0] = "target";
  const reg::PairedPointResult r = reg::register_points(pairs.set, targets, lim);
  const Figures g = figures(r, pairs.set, lim.fle_assumed, target);
  if (a.flag("json")) {
    std::printf("%s\n", points_json(r, pairs.set, g, verdict(r)).text().c_str());
  } else {
    print_points_text(r, pairs.set, g,
                      "paired-point registration: " + std::to_string(r.n) + " fiducials, " + *image_file + " (image) to " +
                          *robot_file + " (robot)");
  }
  const int status = r.status == reg::RegStatus::refused ? 1 : 0;
  if (!dir.empty() && plot(r, pairs.set, g, lim, dir) != 0) return 2;
  return status;
}

}  // namespace pcnl::register_tool
