#include "src/bend/study.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::bend {

std::vector<Vec3> study_path(const EntryFrame& e, double start, double depth, double step, double radius) {
  std::vector<Vec3> out;
  const Vec3 d = e.direction.normalized();
  const Vec3 u = (e.u1 - e.u1.dot(d) * d).normalized();
  for (double s = start; s <= depth + 1e-12; s += step) {
    if (radius <= 0) {
      out.push_back(e.puncture + s * d);
    } else {  // arc length s on a circle tangent to d at the puncture
      const double th = s / radius;
      out.push_back(e.puncture + radius * std::sin(th) * d + radius * (1 - std::cos(th)) * u);
    }
  }
  return out;
}

StudyRun simulate(const BeamModel& model, const EntryFrame& entry, const CompParams& params, const std::vector<Vec3>& path,
                  const StudyOptions& o) {
  StudyRun run;
  run.tool = model.tool().name;
  run.compensated = o.compensate;
  TissueParams plant_tissue = model.tissue();
  plant_tissue.stiffness_scale *= o.plant_scale;
  const BeamModel plant(model.tool(), plant_tissue, model.elements());
  const Compensator comp(model, entry, params);
  std::vector<Vec3> cut{entry.puncture};      // the tract the plant's tip has cut
  std::vector<Vec3> planned{entry.puncture};  // the tract the compensator assumes
  BasePose pose;
  double sq = 0, us_sum = 0;
  const int n = static_cast<int>(path.size());
  const int every = std::max(1, n / std::max(1, o.shapes));
  for (int i = 0; i < n; ++i) {
    const Vec3& w = path[static_cast<std::size_t>(i)];
    planned.push_back(w);
    if (o.compensate) {
      const std::int64_t t0 = o.clock_ns ? o.clock_ns() : 0;
      const Compensation c = o.pareto ? comp.solve_pareto(w, pose, planned.data(), static_cast<int>(planned.size()))
                                      : comp.solve(w, pose, planned.data(), static_cast<int>(planned.size()));
      const double us = o.clock_ns ? static_cast<double>(o.clock_ns() - t0) * 1e-3 : 0.0;
      us_sum += us, run.solve_us_max = std::max(run.solve_us_max, us);
      run.unusable += !c.usable();
      pose = c.pose;
    } else {
      pose = comp.rigid(w);
    }
    const BeamCase pc = comp.make_case(pose, cut.data(), static_cast<int>(cut.size()));
    const BeamResult r = plant.solve(pc);
    const double err = (r.tip - w).norm();
    run.depth.push_back((w - entry.puncture).dot(entry.direction.normalized()));
    run.error.push_back(err);
    run.tips.push_back(r.tip);
    cut.push_back(r.tip);
    sq += err * err;
    run.mean += err / n;
    run.max = std::max(run.max, err);
    if (i % every == every - 1 || i == n - 1) {
      std::vector<Vec3> shape;
      for (int k = 0; k <= 60; ++k) shape.push_back(plant.point(pc, r, model.tool().length * k / 60.0));
      run.shapes.push_back(shape);
    }
  }
  run.rms = n > 0 ? std::sqrt(sq / n) : 0.0;
  run.solve_us_mean = o.compensate && n > 0 ? us_sum / n : 0.0;
  run.plant = o.plant_scale == 1.0 ? "nominal"
                                   : (o.plant_scale < 1 ? "K -" : "K +") +
                                         std::to_string(static_cast<int>(std::lround(std::abs(o.plant_scale - 1) * 100))) + " %";
  return run;
}

}  // namespace pcnl::bend
