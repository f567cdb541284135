// The tool/tissue beam model against closed forms: a cantilever with a tip load (deflection and
// slope) and with a uniform load, Hetényi's semi-infinite beam on an elastic foundation with an
// end force and an end moment; convergence as elements are added; the layered foundation, the
// entry spring and pivot, the tract; no allocation.
#include <cmath>

#include <gtest/gtest.h>

#include "src/bend/beam.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::bend {
namespace {

ToolParams needle() {
  ToolParams t;
  t.name = "18G";
  t.length = 0.100;
  t.outer_diameter = 1.27e-3, t.inner_diameter = 0.84e-3;
  t.youngs_modulus = 200e9;
  return t;
}

TissueParams no_tissue() { return TissueParams{}; }

/// The tool hanging down from `base` (skin far below: nothing inserted).
BeamCase in_air() {
  BeamCase c;
  c.base = Vec3(0.2, 0, 0.3);
  c.axis = -Vec3::UnitZ();
  c.e1 = Vec3::UnitX();
  c.skin_point = Vec3(0, 0, -1);
  c.skin_normal = Vec3::UnitZ();
  c.puncture = c.skin_point;
  return c;
}

TEST(Beam, EiOfAn18GaugeNeedle) { EXPECT_NEAR(needle().ei(), 0.0205, 0.0005) << "spec: ≈ 0.021 N·m²"; }

TEST(Beam, CantileverWithATipLoadMatchesPL3Over3EI) {
  const ToolParams t = needle();
  const BeamModel m(t, no_tissue(), 20);
  BeamCase c = in_air();
  c.tip_force = Vec2(1.0, -0.5);
  const BeamResult r = m.solve(c);
  ASSERT_TRUE(r.ok);
  const double EI = t.ei(), L = t.length;
  EXPECT_NEAR(r.tip_deflection.x(), L * L * L / (3 * EI), 1e-3 * L * L * L / (3 * EI));
  EXPECT_NEAR(r.tip_deflection.x() * 1e3, 16.1, 0.2) << "spec: 18 G steel, 1 N, 100 mm → 16.1 mm";
  EXPECT_NEAR(r.tip_deflection.y(), -0.5 * L * L * L / (3 * EI), 1e-3 * 0.5 * L * L * L / (3 * EI)) << "second plane";
  EXPECT_NEAR(r.w1[2 * 20 + 1], L * L / (2 * EI), 1e-3 * L * L / (2 * EI)) << "tip slope PL²/2EI";
  EXPECT_NEAR(r.tip.x(), 0.2 + r.tip_deflection.x(), 1e-12);
  EXPECT_NEAR(r.peak_curvature, std::hypot(1.0, 0.5) * L / EI, 1e-3 * L / EI) << "M = PL at the clamp";
  EXPECT_EQ(r.depth, 0.0);
}

TEST(Beam, CantileverWithAUniformLoadMatchesQL4Over8EI) {
  const ToolParams t = needle();
  const BeamModel m(t, no_tissue(), 20);
  BeamCase c = in_air();
  c.uniform_load = Vec2(5.0, 0.0);  // N/m
  const BeamResult r = m.solve(c);
  const double EI = t.ei(), L = t.length, q = 5.0;
  EXPECT_NEAR(r.tip_deflection.x(), q * L * L * L * L / (8 * EI), 1e-3 * q * L * L * L * L / (8 * EI));
  EXPECT_NEAR(r.w1[2 * 20 + 1], q * L * L * L / (6 * EI), 1e-3 * q * L * L * L / (6 * EI)) << "slope qL³/6EI";
}

/// Fully embedded: the skin at the clamp, K everywhere, no entry spring; the far (clamped) end
/// is 12 decay lengths away, so the tip end behaves as Hetényi's semi-infinite beam.
struct Embedded {
  ToolParams tool = needle();
  TissueParams tissue;
  BeamCase c;
  double K = 2e4, lambda = 0;
  Embedded() {
    lambda = std::pow(K / (4 * tool.ei()), 0.25);
    tool.length = 12.0 / lambda;
    tissue.layer_count = 1;
    tissue.layers[0] = {"tissue", 1.0, K};
    tissue.entry_stiffness = 0.0;
    c = in_air();
    c.skin_point = c.base;
    c.puncture = c.base;
  }
};

double hetenyi(double K, double lambda, double P, double M0, double x) {
  return 2 * lambda / K * std::exp(-lambda * x) *
         (P * std::cos(lambda * x) - lambda * M0 * (std::cos(lambda * x) - std::sin(lambda * x)));
}

TEST(Beam, SemiInfiniteBeamOnAFoundationMatchesHetenyi) {
  Embedded e;
  const BeamModel m(e.tool, e.tissue, 120);
  const double P = 0.5, M0 = 0.004;
  for (const auto& [p, m0] : {std::pair{P, 0.0}, std::pair{0.0, M0}, std::pair{P, M0}}) {
    BeamCase c = e.c;
    c.tip_force = Vec2(p, 0);
    c.tip_moment = Vec2(-m0, 0);  // Hetényi's M₀ bends the end the other way to our θ-positive moment
    const BeamResult r = m.solve(c);
    ASSERT_TRUE(r.ok);
    const double w0 = hetenyi(e.K, e.lambda, p, m0, 0.0);
    double scale = 0;
    for (int k = 0; k <= 60; ++k) scale = std::max(scale, std::abs(hetenyi(e.K, e.lambda, p, m0, k * 0.05 / e.lambda)));
    EXPECT_NEAR(r.tip_deflection.x(), w0, 0.01 * scale) << "P " << p << " M0 " << m0;
    for (int k = 1; k <= 60; ++k) {
      const double x = k * 0.05 / e.lambda;  // distance from the tip, to 3 decay lengths
      const Vec3 pt = m.point(c, r, e.tool.length - x);
      EXPECT_NEAR(pt.x() - c.base.x(), hetenyi(e.K, e.lambda, p, m0, x), 0.01 * scale) << "x λ = " << x * e.lambda;
    }
  }
}

TEST(Beam, ConvergesAsElementsAreAdded) {
  // A needle 80 mm into layered tissue, the shaft offset at the skin, a bevel force: the tip
  // against a 160-element reference.
  ToolParams t = needle();
  t.length = 0.150;
  t.bevel_force = 0.2;
  TissueParams ts;
  ts.layer_count = 4;
  ts.layers[0] = {"skin", 0.003, 5e4};
  ts.layers[1] = {"fat", 0.017, 5e3};
  ts.layers[2] = {"muscle", 0.025, 2e4};
  ts.layers[3] = {"kidney", 1.0, 1e4};
  BeamCase c = in_air();
  c.skin_point = Vec3(0, 0, 0.3 - 0.07);
  c.puncture = Vec3(0.2015, 0.0005, 0.3 - 0.07);
  const double ref = BeamModel(t, ts, 160).solve(c).tip_deflection.norm();
  ASSERT_GT(ref, 1e-4);
  double last = 1e9;
  for (int n : {5, 10, 20, 40, 80}) {
    const double err = std::abs(BeamModel(t, ts, n).solve(c).tip_deflection.norm() - ref);
    EXPECT_LE(err, last * 1.0001 + 1e-15) << n << " elements";
    last = err;
  }
  EXPECT_LT(last, 1e-3 * ref) << "80 elements within 0.1 % of 160";
  EXPECT_LT(std::abs(BeamModel(t, ts, 40).solve(c).tip_deflection.norm() - ref), 0.01 * ref) << "the default 40 within 1 %";
}

TEST(Beam, SkinSpringPivotTractAndLayers) {
  ToolParams t = needle();
  t.length = 0.150;
  TissueParams ts;
  ts.layer_count = 2;
  ts.layers[0] = {"fat", 0.02, 5e3};
  ts.layers[1] = {"kidney", 1.0, 1e4};
  ts.entry_stiffness = 500;
  BeamCase c = in_air();
  c.skin_point = Vec3(0, 0, 0.22);    // 70 mm inserted
  c.puncture = Vec3(0.203, 0, 0.22);  // the skin was pierced 3 mm to the side
  const BeamModel spring(t, ts, 40);
  const BeamResult rs = spring.solve(c);
  EXPECT_NEAR(rs.depth, 0.070, 1e-12);
  EXPECT_GT(rs.tip_deflection.x(), 0.0) << "the tissue pulls the shaft toward the puncture side";
  EXPECT_GT(rs.entry_stretch, 0.0);
  EXPECT_LT(rs.entry_stretch, 0.003);
  EXPECT_NEAR(rs.entry_energy, 0.5 * 500 * rs.entry_stretch * rs.entry_stretch, 1e-15);
  TissueParams tp = ts;
  tp.pivot = true;
  const BeamResult rp = BeamModel(t, tp, 40).solve(c);
  EXPECT_LT(rp.entry_stretch, 1e-6) << "a hard pivot puts the shaft through the puncture";
  EXPECT_NEAR(spring.point(c, rp, rp.skin_s).x(), 0.203, 1e-6);
  // The clamp's slope makes the shaft overshoot the tissue's rest line (3 mm over); stiffer
  // tissue holds the tip closer to it.
  TissueParams soft = ts, stiff = ts;
  soft.stiffness_scale = 0.5, stiff.stiffness_scale = 2.0;
  const double off_soft = std::abs(BeamModel(t, soft, 40).solve(c).tip_deflection.x() - 0.003);
  const double off_stiff = std::abs(BeamModel(t, stiff, 40).solve(c).tip_deflection.x() - 0.003);
  EXPECT_LT(off_stiff, std::abs(rs.tip_deflection.x() - 0.003));
  EXPECT_LT(std::abs(rs.tip_deflection.x() - 0.003), off_soft);
  // A curved tract pulls the inserted shaft toward it.
  BeamCase ct = c;
  ct.puncture = Vec3(0.2, 0, 0.22);
  Vec3 tract[20];
  for (int i = 0; i < 20; ++i) {
    const double d = 0.005 * i;
    tract[i] = Vec3(0.2 + 0.5 * d * d / 0.3, 0, 0.22 - d);  // bends toward +x, radius 300 mm
  }
  ct.tract = tract, ct.tract_count = 20;
  EXPECT_GT(spring.solve(ct).tip_deflection.x(), 1e-4);
  EXPECT_EQ(ts.stiffness_at(0.01), 5e3);
  EXPECT_EQ(ts.stiffness_at(0.5), 1e4);
}

TEST(Beam, RefusesNonFiniteInputAndNeverAllocates) {
  const BeamModel m(needle(), no_tissue(), 40);
  BeamCase c = in_air();
  pcnl::testing::AllocationScope scope;
  BeamResult r = m.solve(c);
  EXPECT_TRUE(r.ok);
  c.base.x() = NAN;
  r = m.solve(c);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace pcnl::bend
