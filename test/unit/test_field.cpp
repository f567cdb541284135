// The guidance field: demonstration CSV and resampling, the field's physics (analytic gradient,
// transverse stiffness, along-path push, a released point reaching the goal), the cut-off
// build against the dense one within its stated bound, the far field, the file round trip and
// every refusal, and the real-time lookup (interpolation, outside policy, clamp, no heap).
#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/field/field_builder.hpp"
#include "src/field/field_config.hpp"
#include "src/field/field_file.hpp"
#include "src/field/field_lookup.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::field {
namespace {

using kin::Vec3;

std::string error_of(const std::string& csv) {
  try {
    parse_demonstration(csv, "demo.csv");
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

Demonstration line(const Vec3& a, const Vec3& b, int samples) {
  Demonstration d;
  d.source = "line";
  for (int i = 0; i < samples; ++i) {
    const double s = double(i) / (samples - 1);
    d.t.push_back(s);
    d.points.push_back(a + s * (b - a));
  }
  return d;
}

FieldParams params(double push = 1.0, double s = 400.0) {
  FieldParams p;
  p.resample_spacing = 1e-3;
  p.sigma_factor = 1.2;
  p.push = push;
  p.stiffness.outside = s;
  p.damping = 5.0;
  return p;
}

// ------------------------------------------------------------------------- demonstrations

TEST(Demonstrations, ParseTheCsvFormatAndRoundTrip) {
  const Demonstration d =
      parse_demonstration("# expert 1\nt_s,x_m,y_m,z_m\n0,0.1,0,0.2\n\n0.01,0.1,0.001,0.2\r\n0.02,0.1,0.002,0.199\n", "d.csv");
  ASSERT_EQ(d.points.size(), 3u);
  EXPECT_DOUBLE_EQ(d.points[2].z(), 0.199);
  const Demonstration again = parse_demonstration(format_demonstration(d), "again.csv");
  EXPECT_LT((again.points[1] - d.points[1]).norm(), 1e-12);
}

TEST(Demonstrations, EveryBadFileIsRefusedWithFileLineAndColumn) {
  const std::string h = "t_s,x_m,y_m,z_m\n";
  struct Bad {
    std::string csv;
    const char* expect;
  };
  const Bad cases[] = {
      {"", "demo.csv: empty file; expected the header \"t_s,x_m,y_m,z_m\""},
      {"time,x,y,z\n0,0,0,0\n", "demo.csv:1:1: expected the header \"t_s,x_m,y_m,z_m\", found \"time,x,y,z\""},
      {h + "0,0,0,0\n0.1,0.1,zero,0\n", "demo.csv:3:9: y_m: expected a finite number, found \"zero\""},
      {h + "0,0,0,0\n0.1,0.1,nan,0\n", "demo.csv:3:9: y_m: expected a finite number, found \"nan\""},
      {h + "0,0,0,0\n0.1,0.1,0\n", "demo.csv:3:10: z_m: expected 4 comma-separated numbers, found 3"},
      {h + "0,0,0,0\n0.1,0.1,0,0,7\n", "demo.csv:3:12: expected 4 comma-separated numbers, found more"},
      {h + "0,0,0,0\n0,0.1,0,0\n", "demo.csv:3:1: t_s: expected a time after the previous sample's 0"},
      {h + "0,0,0,0\n", "expected at least 2 samples, found 1"},
      {h + "0,0.1,0.1,0.1\n1,0.1,0.1,0.1\n", "the tip never moves"},
  };
  for (const Bad& b : cases) {
    const std::string msg = error_of(b.csv);
    EXPECT_NE(msg.find(b.expect), std::string::npos) << "got: " << msg;
  }
}

TEST(Demonstrations, AnOutlierRowIsRefusedAtItsColumnBeforeAnythingIsResampled) {
  // GIVEN a demonstration with one outlier row (x = 1000 km), WHEN read, THEN the row's x column
  // is named with the workspace box (before the fix it resampled to 1e9 points, > 1 GiB)
  const std::string msg = error_of("t_s,x_m,y_m,z_m\n2.44,0.2,0,0.1\n2.45,1e6,0,0.1\n2.46,0.2,0,0.1\n");
  EXPECT_NE(msg.find("demo.csv:3:6: x_m: expected a position in the workspace [-500 mm, 500 mm]"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found 1e+09 mm"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("millimetres"), std::string::npos) << msg;
}

TEST(Demonstrations, ASampleOutsideTheWorkspaceBoxIsRefused) {
  // GIVEN z = 1000 m (was accepted) THEN the z column of that line is named
  const std::string msg = error_of("t_s,x_m,y_m,z_m\n0,0.2,0,0.1\n0.001,0.2,0,1000\n");
  EXPECT_NE(msg.find("demo.csv:3:13: z_m: expected a position in the workspace [-200 mm, 600 mm]"), std::string::npos) << msg;
}

TEST(Demonstrations, ADemonstrationInMillimetresUnderTheMetreHeaderIsNamedAsSuch) {
  // GIVEN the phantom's tip positions written in millimetres under t_s,x_m,y_m,z_m
  const std::string msg = error_of("t_s,x_m,y_m,z_m\n0,200.0,0.5,140.0\n0.001,200.01,0.5,139.99\n");
  // THEN the first sample is refused and the message says it looks like millimetres
  EXPECT_NE(msg.find("demo.csv:2:3: x_m: expected a position in the workspace"), std::string::npos) << msg;
  EXPECT_NE(msg.find("looks like millimetres"), std::string::npos) << msg;
}

TEST(Demonstrations, AStepLongerThanTheLargestIsRefused) {
  // GIVEN two samples 20 mm apart inside the box, the largest step 5 mm
  const std::string msg = error_of("t_s,x_m,y_m,z_m\n0,0.2,0,0.1\n0.001,0.201,0,0.1\n0.002,0.221,0,0.1\n");
  EXPECT_NE(
      msg.find("demo.csv:4:7: x_m: expected at most 5 mm from the previous sample (demonstrations.max_step_mm), found 20 mm"),
      std::string::npos)
      << msg;
  // AND a step that is fine but the limits are the caller's: a 2 mm largest step refuses 4 mm
  DemoLimits l;
  l.max_step = 0.002;
  EXPECT_THROW(parse_demonstration("t_s,x_m,y_m,z_m\n0,0.2,0,0.1\n1,0.204,0,0.1\n", "d.csv", l), config::ConfigError);
}

TEST(Demonstrations, TheResampledPointCountIsCheckedWhileReadingAgainstTheBudget) {
  // GIVEN a 4 mm zigzag of 400 samples (1.6 m of path) and a budget of 1000 points at 1 mm
  std::string csv = "t_s,x_m,y_m,z_m\n";
  for (int i = 0; i < 400; ++i) csv += std::to_string(i * 1e-3) + (i % 2 ? ",0.204,0,0.1\n" : ",0.2,0,0.1\n");
  DemoLimits l;
  l.max_points = 1000;
  l.spacing = 1e-3;
  try {
    parse_demonstration(csv, "zig.csv", l);
    FAIL() << "accepted";
  } catch (const config::ConfigError& e) {
    // THEN the line where the count passes the budget is named (step 250: 1.0 m, 1002 points),
    // not the end of the file: nothing was resampled
    EXPECT_NE(std::string(e.what()).find("zig.csv:252:1: expected at most 1000 resampled points (demonstrations.max_points"),
              std::string::npos)
        << e.what();
  }
  // AND with the default budget the same file reads
  EXPECT_EQ(parse_demonstration(csv, "zig.csv").points.size(), 400u);
  EXPECT_EQ(resampled_points_bound(1.0, 1e-3), 1002u);
}

TEST(Demonstrations, ResamplingGivesEqualArcLengthSpacingAndKeepsTheEnds) {
  // GIVEN an uneven polyline with a pause (repeated samples) WHEN resampled at 1 mm
  Demonstration d;
  d.points = {Vec3(0, 0, 0), Vec3(0.0003, 0, 0), Vec3(0.0003, 0, 0), Vec3(0.01, 0, 0), Vec3(0.01, 0.0105, 0)};
  const Demonstration r = resample(d, 1e-3);
  // THEN every step is 1 mm but the last (between 0.5 and 1.5 mm), the ends are exact, the
  // length is kept
  ASSERT_GE(r.points.size(), 20u);
  EXPECT_EQ(r.points.front(), d.points.front());
  EXPECT_EQ(r.points.back(), d.points.back());
  for (std::size_t i = 1; i + 1 < r.points.size(); ++i) {  // all but the last interval
    const Vec3 a = r.points[i - 1], b = r.points[i];
    // along the polyline; straight-line distance is shorter only across the corner
    EXPECT_LE((b - a).norm(), 1e-3 + 1e-12) << i;
    if (a.x() < 0.0099 || b.x() < 0.0099) continue;
    EXPECT_NEAR((b - a).norm(), 1e-3, 1e-12) << i;
  }
  const double last = (r.points.back() - r.points[r.points.size() - 2]).norm();
  EXPECT_GE(last, 0.5e-3);
  EXPECT_LT(last, 1.5e-3);
  EXPECT_NEAR(arc_length(r.points), arc_length(d.points), 3e-4);  // corner cut ≤ one spacing
}

// ------------------------------------------------------------------------- the physics

TEST(FieldPhysics, TheBuildersExpIsExact) {
  double worst = 0;
  for (double x = -700; x <= 0; x += 0.0173) worst = std::max(worst, std::abs(exp_nonpositive(x) / std::exp(x) - 1));
  EXPECT_LT(worst, 1e-15);
  EXPECT_EQ(exp_nonpositive(0.0), 1.0);
  EXPECT_EQ(exp_nonpositive(5.0), 1.0) << "clamped to x <= 0";
  EXPECT_GT(exp_nonpositive(-1e9), 0.0) << "clamped at -700: no underflow to 0/0";
}

TEST(FieldPhysics, AnalyticGradientMatchesCentralDifferences) {
  FieldParams p = params();
  p.stiffness.kind = Stiffness::Kind::tissue_sphere;  // per-point stiffness varies
  p.stiffness.center = Vec3(0.2, 0, 0.1);
  p.stiffness.radius = 0.02;
  std::vector<Demonstration> demos = {line(Vec3(0.2, 0, 0.16), Vec3(0.2, 0.01, 0.09), 50),
                                      line(Vec3(0.21, 0, 0.16), Vec3(0.2, 0.012, 0.09), 30)};
  const std::vector<KernelPoint> pts = kernel_points(demos, p);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 0.004);
  double worst = 0;
  for (int k = 0; k < 300; ++k) {
    const KernelPoint& base = pts[rng() % pts.size()];
    const Vec3 x = base.p + Vec3(n(rng), n(rng), n(rng));
    const FieldValue v = evaluate(pts, x);
    const double h = 1e-7;
    Vec3 fd;
    for (int a = 0; a < 3; ++a) {
      Vec3 e = Vec3::Zero();
      e[a] = h;
      fd[a] = (evaluate(pts, x + e).phi - evaluate(pts, x - e).phi) / (2 * h);
    }
    worst = std::max(worst, (fd - v.grad).norm() / std::max(1.0, v.grad.norm()));
  }
  EXPECT_LT(worst, 1e-5);
}

TEST(FieldPhysics, StiffnessIsHigherInsideTheTissue) {
  // GIVEN a tissue half-space below z = 0.05 m, 300 N/m outside, 900 N/m inside, 10 mm blend
  Stiffness s;
  s.kind = Stiffness::Kind::tissue_plane;
  s.outside = 300, s.inside = 900, s.transition = 0.01;
  s.center = Vec3(0, 0, 0.05);
  s.normal = Vec3(0, 0, 1);
  EXPECT_DOUBLE_EQ(s.at(Vec3(0, 0, 0.08)), 300);
  EXPECT_DOUBLE_EQ(s.at(Vec3(0, 0, 0.02)), 900);
  EXPECT_DOUBLE_EQ(s.at(Vec3(0, 0, 0.05)), 600);
  // THEN the restoring force along a vertical demonstration triples inside
  FieldParams p = params(0.0);
  p.stiffness = s;
  const std::vector<KernelPoint> pts = kernel_points({line(Vec3(0, 0, 0.1), Vec3(0, 0, 0), 400)}, p);
  const double out = -evaluate(pts, Vec3(0.0005, 0, 0.08)).force().x();
  const double in = -evaluate(pts, Vec3(0.0005, 0, 0.02)).force().x();
  EXPECT_NEAR(out, 300 * 0.0005, 0.05 * 300 * 0.0005);
  EXPECT_NEAR(in, 900 * 0.0005, 0.05 * 900 * 0.0005);
  s.kind = Stiffness::Kind::tissue_sphere;
  s.center = Vec3::Zero(), s.radius = 0.03;
  EXPECT_DOUBLE_EQ(s.at(Vec3(0, 0, 0.0)), 900);
  EXPECT_DOUBLE_EQ(s.at(Vec3(0.1, 0, 0.0)), 300);
}

TEST(FieldPhysics, TransverseRestoringForceIsTheStiffnessTimesTheOffset) {
  // GIVEN a straight 100 mm demonstration, no push, 400 N/m
  const std::vector<KernelPoint> pts = kernel_points({line(Vec3(0, 0, 0.1), Vec3(0, 0, 0), 400)}, params(0.0, 400));
  for (double off : {0.0002, 0.0005, 0.001}) {
    // WHEN displaced sideways from the middle THEN pulled back with ≈ s·offset
    const Vec3 f = evaluate(pts, Vec3(off, 0, 0.05)).force();
    EXPECT_NEAR(f.x(), -400 * off, 0.05 * 400 * off) << off;
    EXPECT_NEAR(f.z(), 0.0, 0.02 * 400 * off) << off;
  }
}

TEST(FieldPhysics, AlongThePathTheForceIsThePushAwayFromTheEnds) {
  for (double push : {0.5, 1.0, 2.0}) {
    const std::vector<KernelPoint> pts = kernel_points({line(Vec3(0, 0, 0.1), Vec3(0, 0, 0), 400)}, params(push));
    for (double z : {0.08, 0.05, 0.02}) {
      const Vec3 f = evaluate(pts, Vec3(0, 0, z + 0.0003)).force();  // between two kernel points
      EXPECT_NEAR(-f.z(), push, 0.03 * push) << "push " << push << " at z " << z;
      EXPECT_NEAR(f.x(), 0.0, 1e-9);
    }
  }
}

TEST(FieldPhysics, APointReleasedNearThePathReachesTheGoal) {
  // A curved 80 mm demonstration, the field on a grid, a 0.1 kg hand released 4 mm off the path.
  Demonstration d;
  for (int i = 0; i <= 400; ++i) {
    const double s = i / 400.0;
    d.t.push_back(s);
    d.points.emplace_back(0.2 + 0.015 * std::sin(2.5 * s), 0.02 * s, 0.16 - 0.07 * s);
  }
  FieldParams p = params(1.0);
  const std::vector<KernelPoint> pts = kernel_points({d}, p);
  GridSpec g;
  g.origin = Vec3(0.17, -0.02, 0.07);
  g.spacing = 0.001;
  g.dims = {61, 61, 111};
  const FieldGrid f = build_field(pts, g, p);
  const FieldLookup look(f, OutsidePolicy::zero_force, 8.0);
  Vec3 x = d.points[10] + Vec3(0.004, 0, 0), v = Vec3::Zero();
  const double m = 0.1, dt = 1e-4;
  for (int k = 0; k < 100000; ++k) {  // 10 s
    const GuidanceForce fo = look.force(x, v);
    ASSERT_TRUE(fo.inside) << "left the grid at step " << k;
    v += dt * fo.force / m;
    x += dt * v;
  }
  EXPECT_LT((x - d.points.back()).norm(), 0.002) << "ended at " << x.transpose();
  EXPECT_LT(v.norm(), 0.01);
}

TEST(FieldPhysics, TheFarFieldIsDefinedAndPullsTowardThePath) {
  const std::vector<KernelPoint> pts = kernel_points({line(Vec3(0, 0, 0.1), Vec3(0, 0, 0), 100)}, params());
  for (double d : {0.05, 0.5, 5.0}) {
    const FieldValue v = evaluate(pts, Vec3(d, 0, 0.05));
    ASSERT_TRUE(std::isfinite(v.phi) && v.grad.allFinite() && std::isfinite(v.psi)) << d;
    EXPECT_LT(v.force().x(), 0.0) << "not pulled back from " << d << " m";
    EXPECT_NEAR(v.psi, 5.0, 1e-9);
  }
}

// ------------------------------------------------------------------------- builds

struct Built {
  FieldGrid dense, cut;
  BuildReport dense_report, cut_report;
};

Built build_both(int threads) {
  std::vector<Demonstration> demos;
  for (int k = 0; k < 4; ++k) {
    Demonstration d;
    for (int i = 0; i <= 200; ++i) {
      const double s = i / 200.0;
      d.t.push_back(s);
      d.points.emplace_back(0.2 + 0.002 * k + 0.01 * std::sin(3 * s + k), 0.03 * s, 0.16 - 0.06 * s);
    }
    demos.push_back(d);
  }
  FieldParams p = params();
  const std::vector<KernelPoint> pts = kernel_points(demos, p);
  GridSpec g;
  g.origin = Vec3(0.17, -0.02, 0.08);
  g.spacing = 0.0025;
  g.dims = {28, 28, 36};
  Built b;
  FieldParams dense = p;
  dense.cutoff_weight = 0.0;
  b.dense = build_field(pts, g, dense, threads, {}, &b.dense_report);
  b.cut = build_field(pts, g, p, threads, {}, &b.cut_report);
  return b;
}

TEST(FieldBuild, CutOffMatchesTheDenseBuildWithinItsStatedBound) {
  const Built b = build_both(2);
  double worst_f = 0, worst_psi = 0;
  for (std::size_t i = 0; i < b.dense.data.size(); i += 4) {
    const Vec3 a(b.dense.data[i], b.dense.data[i + 1], b.dense.data[i + 2]);
    const Vec3 c(b.cut.data[i], b.cut.data[i + 1], b.cut.data[i + 2]);
    // Both are stored as float: compare with the storage rounding added to the bound.
    worst_f = std::max(worst_f, (a - c).norm() - 2e-7 * a.norm());
    worst_psi = std::max(worst_psi, std::abs(double(b.dense.data[i + 3]) - double(b.cut.data[i + 3])) - 1e-6);
  }
  EXPECT_GT(b.cut_report.force_error_bound, 0.0);
  EXPECT_LT(b.cut_report.force_error_bound, 1e-3) << "the default cut-off should be tight";
  EXPECT_LE(worst_f, b.cut_report.force_error_bound);
  EXPECT_LE(worst_psi, b.cut_report.damping_error_bound + 1e-9);
  EXPECT_LT(b.cut_report.mean_contributions, b.dense_report.mean_contributions / 3);
  RecordProperty("max_difference_n", std::to_string(worst_f));
  RecordProperty("stated_bound_n", std::to_string(b.cut_report.force_error_bound));
}

TEST(FieldBuild, ThreadCountDoesNotChangeTheResultAndNothingIsNan) {
  const Built one = build_both(1), two = build_both(2);
  EXPECT_EQ(one.cut.data, two.cut.data);
  for (float v : two.cut.data) ASSERT_TRUE(std::isfinite(v));
}

TEST(FieldBuild, ReportsProgressUpToCompletion) {
  const std::vector<KernelPoint> pts = kernel_points({line(Vec3(0, 0, 0.1), Vec3(0, 0, 0), 100)}, params());
  GridSpec g;
  g.origin = Vec3(-0.02, -0.02, -0.01);
  g.spacing = 0.001;
  g.dims = {41, 41, 121};
  std::vector<double> seen;
  build_field(pts, g, params(), 2, [&](double f) { seen.push_back(f); });
  ASSERT_FALSE(seen.empty());
  EXPECT_DOUBLE_EQ(seen.back(), 1.0);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1]);
}

// ------------------------------------------------------------------------- file

FieldGrid small_field() {
  const std::vector<KernelPoint> pts = kernel_points({line(Vec3(0, 0, 0.02), Vec3(0, 0, 0), 40)}, params());
  GridSpec g;
  g.origin = Vec3(-0.005, -0.005, -0.005);
  g.spacing = 0.001;
  g.dims = {11, 11, 31};
  FieldGrid f = build_field(pts, g, params());
  f.demo_hash = 0x1234;
  return f;
}

std::string refusal(std::vector<std::uint8_t> bytes) {
  try {
    parse_field(bytes.data(), bytes.size(), "f.field");
  } catch (const FieldFileError& e) {
    return e.what();
  }
  return "(accepted)";
}

constexpr std::size_t kHeader = 180;  // bytes, the last 4 its CRC

void fix_header_crc(std::vector<std::uint8_t>& b) {
  const std::uint32_t c = crc32(b.data(), kHeader - 4);
  std::memcpy(b.data() + kHeader - 4, &c, 4);
}

TEST(FieldFile, RoundTripsExactly) {
  const FieldGrid f = small_field();
  const std::string path = ::testing::TempDir() + "/round.field";
  save_field(f, path);
  const FieldGrid g = load_field(path);
  EXPECT_EQ(g.data, f.data);
  EXPECT_EQ(g.grid.dims, f.grid.dims);
  EXPECT_EQ(g.grid.origin, f.grid.origin);
  EXPECT_EQ(g.demo_hash, 0x1234u);
  EXPECT_EQ(g.demo_points, f.demo_points);
  EXPECT_DOUBLE_EQ(g.params.push, f.params.push);
}

TEST(FieldFile, EveryDamagedFileIsRefusedWithItsReason) {
  const std::vector<std::uint8_t> good = serialize(small_field());
  ASSERT_EQ(refusal(good), "(accepted)");
  auto with = [&](auto change) {
    std::vector<std::uint8_t> b = good;
    change(b);
    return refusal(b);
  };
  EXPECT_NE(with([](auto& b) { b.resize(100); }).find("truncated"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b.resize(b.size() - 1); }).find("truncated"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b.push_back(0); }).find("trailing bytes"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b[0] = 'X'; }).find("not a pcnl field file"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b[20] ^= 1; }).find("header checksum mismatch"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b[500] ^= 1; }).find("payload checksum mismatch"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b[8] = 2, fix_header_crc(b); }).find("version 2, expected 1"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b[48] = 12, fix_header_crc(b); }).find("payload of"), std::string::npos);
  EXPECT_NE(with([](auto& b) { b[48] = 1, b[49] = 0, fix_header_crc(b); }).find("expected 2 to 1024 nodes, found 1"),
            std::string::npos);
  EXPECT_NE(with([](auto& b) {
              const float nan = NAN;
              std::memcpy(b.data() + kHeader + 40, &nan, 4);
              const std::uint32_t c = crc32(b.data() + kHeader, b.size() - kHeader - 4);
              std::memcpy(b.data() + b.size() - 4, &c, 4);
            }).find("non-finite value at node 2"),
            std::string::npos);
  EXPECT_NE(refusal({}).find("f.field: not a pcnl field file"), std::string::npos);
  try {
    load_field("/nonexistent.field");
    FAIL();
  } catch (const FieldFileError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent.field: cannot open"), std::string::npos);
  }
}

TEST(FieldFile, RandomDamageIsAlwaysRefusedCleanly) {
  // The loader's fuzz harness, deterministic: flips, truncations and random bytes.
  const std::vector<std::uint8_t> good = serialize(small_field());
  std::mt19937_64 rng(99);
  int refused = 0;
  for (int k = 0; k < 20000; ++k) {
    std::vector<std::uint8_t> b = good;
    switch (k % 4) {
      case 0: b[rng() % b.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8)); break;
      case 1: b.resize(rng() % b.size()); break;
      case 2:
        for (int j = 0; j < 8; ++j) b[rng() % kHeader] = static_cast<std::uint8_t>(rng());
        break;
      case 3: b.assign(rng() % 400, static_cast<std::uint8_t>(rng())); break;
    }
    try {
      const FieldGrid f = parse_field(b.data(), b.size(), "fuzz");
      ASSERT_EQ(f.data.size(), static_cast<std::size_t>(f.grid.nodes()) * 4);
    } catch (const FieldFileError&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 19900);
}

// ------------------------------------------------------------------------- lookup

TEST(FieldLookup, InterpolatesExactlyAtNodesAndLinearlyBetween) {
  FieldGrid f;
  f.grid.origin = Vec3(0.1, 0.2, 0.3);
  f.grid.spacing = 0.01;
  f.grid.dims = {4, 5, 6};
  f.data.resize(static_cast<std::size_t>(f.grid.nodes()) * 4);
  auto lin = [](const Vec3& x) { return Vec3(1 + 2 * x.x(), -3 * x.y() + x.z(), 0.5); };
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 4; ++i) {
        const Vec3 v = lin(f.grid.node(i, j, k));
        float* c = &f.data[4 * static_cast<std::size_t>(i + 4 * (j + 5 * k))];
        c[0] = float(v.x()), c[1] = float(v.y()), c[2] = float(v.z()), c[3] = 2.0f;
      }
  const FieldLookup look(f, OutsidePolicy::zero_force, 100.0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 1000; ++k) {
    const Vec3 x = f.grid.origin + Vec3(0.03 * u(rng), 0.04 * u(rng), 0.05 * u(rng));
    const GuidanceForce g = look.force(x, Vec3(0.1, 0, 0));
    ASSERT_TRUE(g.inside);
    EXPECT_LT((g.force - (lin(x) - Vec3(0.2, 0, 0))).norm(), 1e-5);
  }
}

TEST(FieldLookup, OutsideTheGridFollowsThePolicyAndSaysSo) {
  const FieldGrid f = small_field();
  const FieldLookup zero(f, OutsidePolicy::zero_force, 8.0), border(f, OutsidePolicy::clamp_to_border, 8.0);
  const Vec3 out(0.0, 0.0, 0.2), edge(0.0, 0.0, f.grid.origin.z() + f.grid.spacing * 30);
  const GuidanceForce z = zero.force(out, Vec3::Zero());
  EXPECT_FALSE(z.inside);
  EXPECT_TRUE(z.force.isZero());
  const GuidanceForce b = border.force(out, Vec3::Zero());
  EXPECT_FALSE(b.inside);
  EXPECT_LT((b.force - border.force(edge, Vec3::Zero()).force).norm(), 1e-6);
  EXPECT_FALSE(zero.force(Vec3(NAN, 0, 0), Vec3::Zero()).inside);
  EXPECT_TRUE(zero.force(Vec3(NAN, 0, 0), Vec3::Zero()).force.isZero());
  EXPECT_TRUE(border.force(Vec3(0, INFINITY, 0), Vec3::Zero()).force.isZero());
}

TEST(FieldLookup, ClampsToTheDeviceAndDoesNotAllocate) {
  const FieldGrid f = small_field();
  const FieldLookup look(f, OutsidePolicy::zero_force, 0.5);
  const Vec3 far(0.004, 0.004, 0.01);  // 5.7 mm off the path at 400 N/m: above 0.5 N
  pcnl::testing::AllocationScope scope;
  GuidanceForce g;
  for (int k = 0; k < 1000; ++k) g = look.force(far, Vec3(0, 0, 0.001 * k));
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(g.clamped);
  EXPECT_NEAR(g.force.norm(), 0.5, 1e-12);
  EXPECT_GT(g.requested, 0.5);
}

// ------------------------------------------------------------------------- config

TEST(FieldConfig, TheShippedFileLoadsAndBadValuesAreNamed) {
  const FieldConfig c = load_field_config(pcnl::testing::repo_path("config/field.toml"));
  EXPECT_DOUBLE_EQ(c.params.resample_spacing, 1e-3);
  EXPECT_EQ(c.resolution, 128);
  EXPECT_EQ(c.outside, OutsidePolicy::zero_force);
  EXPECT_DOUBLE_EQ(c.demo.box_min.z(), -0.2);
  EXPECT_DOUBLE_EQ(c.demo.box_max.x(), 0.5);
  EXPECT_DOUBLE_EQ(c.demo.max_step, 0.005);
  EXPECT_EQ(c.demo.max_points, 1000000u);
  EXPECT_DOUBLE_EQ(c.demo.spacing, 1e-3);
  EXPECT_DOUBLE_EQ(c.route_margin, 0.005);
  EXPECT_DOUBLE_EQ(c.force_factor, 3.0);
  try {
    parse_field_config("[field]\nresample_spacing_mm = 1\nsigma_factor = 9\n", "f.toml");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("f.toml:3:16: field.sigma_factor: expected"), std::string::npos) << e.what();
  }
}

TEST(FieldConfig, TheDemonstrationAndLoadChecksCannotBeSwitchedOff) {
  // GIVEN the shipped file with one value of the new tables changed THEN the key is named
  std::ifstream in(pcnl::testing::repo_path("config/field.toml"));
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const struct {
    const char *from, *to, *expect;
  } cases[] = {
      {"max_step_mm      = 5", "max_step_mm      = 1e308",
       "f.toml:33:20: demonstrations.max_step_mm: expected a value in [0.01, 100] mm, found 1e+308"},
      {"max_points       = 1000000", "max_points       = 100000000000", "demonstrations.max_points"},
      {"workspace_max_mm = [500, 500, 600]", "workspace_max_mm = [500, 500, -300]",
       "demonstrations.workspace_max_mm: element 3: expected at least workspace_min_mm + 1 mm (-199), found -300"},
      {"force_factor    = 3", "force_factor    = 1e9", "load.force_factor: expected a value in [1, 100], found 1e+09"},
      {"route_margin_mm = 5", "route_margin_mm = -1", "load.route_margin_mm: expected a value in [0, 100] mm, found -1"},
  };
  for (const auto& c : cases) {
    std::string t = text;
    const std::size_t at = t.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    t.replace(at, std::strlen(c.from), c.to);
    try {
      parse_field_config(t, "f.toml");
      ADD_FAILURE() << "accepted " << c.to;
    } catch (const config::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
    }
  }
}

// ------------------------------------------------------------------------- route check (pcnld at load)

FieldGrid route_grid(float scale) {
  // a 40 mm cube at 0.2, 0, 0.1 with a field along the x axis
  const std::vector<KernelPoint> pts = kernel_points({line(Vec3(0.19, 0, 0.1), Vec3(0.21, 0, 0.1), 50)}, params());
  GridSpec g;
  g.origin = Vec3(0.18, -0.02, 0.08);
  g.spacing = 0.04 / 15;
  g.dims = {16, 16, 16};
  FieldGrid f = build_field(pts, g, params(), 1);
  for (float& v : f.data) v *= scale;
  return f;
}

TEST(RouteCheck, ARouteInsideTheGridWithItsMarginAndSmallForcesPasses) {
  const FieldGrid f = route_grid(1.0f);
  const RouteCheck c = check_route(f, {Vec3(0.19, 0, 0.1), Vec3(0.2, 0.001, 0.1), Vec3(0.21, 0, 0.1)}, 0.005, 9.0);
  EXPECT_EQ(c.fault, RouteCheck::Fault::none);
  EXPECT_NEAR(c.depth, 0.01, 1e-9);  // x = 0.19 and 0.21 are 10 mm from the faces
  EXPECT_GT(c.largest_force, 0.0);
  EXPECT_LT(c.largest_force, 9.0);
}

TEST(RouteCheck, APointCloserToTheGridsFaceThanTheMarginIsNamed) {
  const FieldGrid f = route_grid(1.0f);
  const RouteCheck c = check_route(f, {Vec3(0.2, 0, 0.1), Vec3(0.2, 0, 0.117), Vec3(0.2, 0, 0.15)}, 0.005, 9.0);
  EXPECT_EQ(c.fault, RouteCheck::Fault::outside);
  EXPECT_EQ(c.index, 1u);
  EXPECT_NEAR(c.depth, 0.003, 1e-9);
}

TEST(RouteCheck, ForcesAlongTheRouteBeyondTheLimitAreNamed) {
  // GIVEN the same field scaled ×1000 (a millimetre-built field) THEN the first point is named
  const FieldGrid f = route_grid(1000.0f);
  const RouteCheck c = check_route(f, {Vec3(0.195, 0.002, 0.1), Vec3(0.2, 0, 0.1)}, 0.005, 9.0);
  EXPECT_EQ(c.fault, RouteCheck::Fault::force);
  EXPECT_EQ(c.index, 0u);
  EXPECT_GT(c.largest_force, 9.0);
}

}  // namespace
}  // namespace pcnl::field
