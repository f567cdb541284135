#include "tools/pcnl-register/check_cmd.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <ctime>

#include "src/config/toml_table.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/chain.hpp"
#include "src/reg/reg_config.hpp"
#include "src/reg/registration_limits.hpp"
#include "tools/pcnl-register/report.hpp"
#include "tools/pcnl-register/scenario_input.hpp"

namespace pcnl::register_tool {

namespace {

using reg::Vec3;

constexpr const char* kTool = "pcnl-register";

/// The path file's scenario_hash, read before the path is loaded (the loader refuses a path of
/// another scenario as bad input; the chain check names it with both values instead).
std::uint64_t path_scenario_hash(const std::string& file) {
  const config::TomlDocument doc = config::TomlDocument::parse_file(file);
  config::TomlTable t = config::TomlTable::root(doc);
  const std::string h = t.string("scenario_hash");
  const bool hex = h.size() == 16 && std::all_of(h.begin(), h.end(), [](char c) { return std::isxdigit(static_cast<unsigned char>(c)) != 0; });
  if (!hex) t.fail("scenario_hash", "expected 16 hex digits, found \"" + h + "\"");
  return std::stoull(h, nullptr, 16);
}

/// The fit's geometry from the registration file's fit fiducials (as pcnld's `register use`).
reg::FiducialGeometry fit_geometry(const reg::RegistrationRecord& rec) {
  reg::Points fit(3, 0);
  for (const reg::RegistrationFiducialRecord& f : rec.fiducials) {
    if (f.role != "fit" || fit.cols() >= reg::kMaxFiducials) continue;
    fit.conservativeResize(3, fit.cols() + 1);
    fit.col(fit.cols() - 1) = Vec3(f.image_mm[0], f.image_mm[1], f.image_mm[2]) * 1e-3;
  }
  return reg::fiducial_geometry(fit);
}

}  // namespace

int check_cmd(const std::string& registration_file, const cli::Args& a) {
  const auto scenario_file = a.value("scenario"), cal_file = a.value("calibration"), path_file = a.value("path");
  if (!scenario_file || !cal_file || !path_file) {
    throw cli::UsageError("check: expected reg.toml, --scenario S.toml, --calibration cal.toml and --path path.toml");
  }
  const std::string limits_file = cli::config_file(kTool, a, "config", "registration.toml");
  const reg::CalibrationLimits cal_lim = reg::load_calibration_limits(limits_file);
  const reg::RegistrationLimits lim = reg::load_registration_limits(limits_file);
  const plan::Scenario scenario = plan::load_scenario(*scenario_file);
  const std::int64_t now = static_cast<std::int64_t>(std::time(nullptr));
  // As pcnld's `use` loads them: a time ahead of the clock is refused.
  const reg::CalibrationRecord cal = reg::load_calibration(*cal_file, now);
  const reg::RegistrationRecord rec = reg::load_registration(registration_file, now);
  const std::uint64_t path_hash = path_scenario_hash(*path_file);

  reg::ChainInputs in;
  in.cal = &cal;
  in.reg = &rec;
  in.scenario_hash = scenario.hash;
  in.path_scenario_hash = path_hash;
  in.tool_id = a.value_or("tool-id", cal.tool_id), in.robot_serial = a.value_or("robot-serial", cal.robot_serial);
  in.now_s = now;
  in.max_age_min = lim.max_age / 60.0;
  in.cal_max_age_days = cal_lim.max_age_days;
  const reg::ChainVerdict v = reg::check_chain(in);

  // The TRE along the path only for a chain that holds (the path belongs to this scenario then).
  PathTre along;
  double fle = 0.0;
  std::string tre_refusal;
  if (v.ok) {
    const plan::PlannedPath path = plan::load_path_file(*path_file, scenario);
    fle = std::max(rec.quality.fle_assumed_mm, rec.quality.fle_estimated_mm) * 1e-3;
    along = path_tre(fit_geometry(rec), fle, path.control);
    if (along.max() > lim.max_predicted_tre) {
      const Vec3& p = along.points[static_cast<std::size_t>(along.worst)];
      char b[320];
      std::snprintf(b, sizeof b,
                    "predicted TRE %.3f mm at %.1f mm along the path, (%.1f, %.1f, %.1f) mm in the scenario frame, above "
                    "max_predicted_tre_mm %.2f: add fiducials around that part of the path",
                    along.max() * 1e3, along.s[static_cast<std::size_t>(along.worst)] * 1e3, p.x() * 1e3, p.y() * 1e3, p.z() * 1e3,
                    lim.max_predicted_tre * 1e3);
      tre_refusal = b;
    }
  }
  const bool ok = v.ok && tre_refusal.empty();
  const std::string reason = !v.ok ? v.reason : tre_refusal;
  const std::string check = !v.ok ? reg::chain_check_name(v.check) : tre_refusal.empty() ? "none" : "predicted_tre";
  const auto hx = [](std::uint64_t h) { return plan::hash_hex(h); };
  const std::uint64_t g = reg::registration_hash(rec);
  const bool measured = !along.tre.empty();
  const auto at = [&](int i) { return along.points[static_cast<std::size_t>(i)]; };
  if (a.flag("json")) {
    Json j;
    j.str("status", ok ? "accepted" : "refused").raw("reason", ok ? "null" : Json::quote(reason)).str("check", check);
    j.boolean("chain_ok", v.ok);
    Json h;
    h.str("scenario", hx(scenario.hash)).str("registration_scenario", hx(rec.scenario_hash)).str("path_scenario", hx(path_hash));
    h.str("calibration", hx(cal.hash)).str("registration_calibration", hx(rec.calibration_hash)).str("registration", hx(g));
    j.raw("hashes", h.text());
    j.boolean("verified", rec.verified).str("registration_created", rec.created).str("calibration_created", cal.created);
    j.num("fle_mm", measured ? fle * 1e3 : -1.0).num("max_predicted_tre_mm", lim.max_predicted_tre * 1e3);
    if (measured) {
      Json p;
      p.integer("samples", static_cast<long>(along.tre.size())).num("length_mm", along.s.back() * 1e3);
      p.num("max_predicted_tre_mm", along.max() * 1e3).num("at_s_mm", along.s[static_cast<std::size_t>(along.worst)] * 1e3);
      p.raw("at_mm", Json::mm3(at(along.worst))).raw("at_base_mm", Json::mm3(rec.base_from_image(at(along.worst))));
      p.num("entry_tre_mm", along.tre.front() * 1e3).num("target_tre_mm", along.tre.back() * 1e3);
      j.raw("path", p.text());
    } else {
      j.null("path");
    }
    std::printf("%s\n", j.text().c_str());
  } else {
    if (v.ok) {
      std::printf("chain ok: scenario %s (%s), calibration %s (%s), registration %s (%s, verified %s), path %s (scenario %s)\n",
                  scenario.name.c_str(), hx(scenario.hash).c_str(), cal_file->c_str(), hx(cal.hash).c_str(),
                  registration_file.c_str(), hx(g).c_str(), rec.verified_at.c_str(), path_file->c_str(), hx(path_hash).c_str());
    } else {
      std::printf("chain REFUSED (%s): %s\n", check.c_str(), v.reason.c_str());
      std::printf("  hashes: scenario %s (registration says %s, path says %s); calibration %s (registration says %s)\n",
                  hx(scenario.hash).c_str(), hx(rec.scenario_hash).c_str(), hx(path_hash).c_str(), hx(cal.hash).c_str(),
                  hx(rec.calibration_hash).c_str());
    }
    if (measured) {
      std::printf("predicted TRE along the path (FLE %s mm, %zu samples over %s mm): max %s mm at %s mm (limit %s), entry %s mm, "
                  "target %s mm\n",
                  mm(fle).c_str(), along.tre.size(), mm(along.s.back(), 1).c_str(), mm(along.max()).c_str(),
                  mm(along.s[static_cast<std::size_t>(along.worst)], 1).c_str(), mm(lim.max_predicted_tre, 2).c_str(),
                  mm(along.tre.front()).c_str(), mm(along.tre.back()).c_str());
    }
    if (!tre_refusal.empty()) std::printf("REFUSED: %s\n", tre_refusal.c_str());
  }
  return ok ? 0 : 1;
}

}  // namespace pcnl::register_tool
