// The Falcon's packet codec and kinematics against the spec's own tables (§4 examples, §10 test
// vectors, computed from the model): byte-exact packets, resynchronisation on '<', IK angles
// and encoder counts, FK positions, the corrected Jacobian rows and finite differences, FK∘IK
// round trips over the workspace, cold-start FK over the whole box with its far corners (the
// fallback seeds), and force → commands with proportional scaling.
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "src/falcon/kinematics.hpp"
#include "src/falcon/packet.hpp"

namespace pcnl::falcon {
namespace {

std::string text(const Packet& p) { return std::string(p.begin(), p.end()); }
Packet packet(const std::string& s) {
  Packet p{};
  for (int i = 0; i < 16; ++i) p[i] = static_cast<std::uint8_t>(s[i]);
  return p;
}
constexpr double kDeg = M_PI / 180.0;

TEST(FalconPacket, CommandsEncodeAsTheSpecShowsThem) {
  EXPECT_EQ(text(encode_command({{0, 0, 0}, 0, false})), "<AAAAAAAAAAAAAA>");
  EXPECT_EQ(text(encode_command({{0, 0, 0}, kLedRed, true})), "<AAAAAAAAAAAAJA>");
  EXPECT_EQ(text(encode_command({{252, 252, 252}, kLedGreen, true})), "<MPAAMPAAMPAADA>");
  EXPECT_EQ(text(encode_command({{-179, 606, -427}, kLedGreen, true})), "<NEPPOFCAFFOPDA>");
  EXPECT_EQ(text(encode_command({{4095, -4095, 0}, kLedBlue, true})), "<PPPABAAPAAAAFA>");
  EXPECT_EQ(text(encode_command({{9000, -9000, 0}, kLedBlue, true})), "<PPPABAAPAAAAFA>") << "clamped to ±4095";
  EXPECT_EQ(text(encode_command({{0, 0, 0}, 0xFF, true})), "<AAAAAAAAAAAAPA>") << "LEDs masked to 0x0E";
  Command c;
  ASSERT_TRUE(decode_command(packet("<NEPPOFCAFFOPDA>"), c));
  EXPECT_EQ(c.motor, (std::array<int, 3>{-179, 606, -427}));
  EXPECT_TRUE(c.homing);
  EXPECT_EQ(c.leds, kLedGreen);
}

TEST(FalconPacket, StatusDecodesEncodersButtonsAndHomedFlags) {
  const Packet a{0x3C, 0x49, 0x44, 0x50, 0x50, 0x49, 0x44, 0x50, 0x50, 0x49, 0x44, 0x50, 0x50, 0xB1, 0x41, 0x3E};
  Status s;
  ASSERT_TRUE(decode_status(a, s));
  EXPECT_EQ(s.encoder, (std::array<std::int16_t, 3>{-200, -200, -200}));
  EXPECT_TRUE(s.all_homed());
  EXPECT_EQ(s.buttons, 0);
  EXPECT_EQ(encode_status(s), a);
  const Packet b{0x3C, 0x4D, 0x44, 0x41, 0x41, 0x48, 0x4A, 0x4E, 0x50, 0x49, 0x4F, 0x41, 0x41, 0xB5, 0x41, 0x3E};
  ASSERT_TRUE(decode_status(b, s));
  EXPECT_EQ(s.encoder, (std::array<std::int16_t, 3>{60, -617, 232}));
  EXPECT_EQ(s.buttons, 0x4) << "CENTER";
  const Packet n{'<', 0x4A, 0x46, 0x4B, 0x50, 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', 'A', '>'};
  ASSERT_TRUE(decode_status(n, s));
  EXPECT_EQ(s.encoder[0], -1447);
  EXPECT_FALSE(decode_status(packet("<AAAAAAAAAAAAAAX"), s));
}

TEST(FalconPacket, TheReaderResynchronisesOnGarbageAndMisalignment) {
  PacketReader r;
  const std::string stream = std::string("xx<A") + "<AAAAAAAAAAAAAA>" + "<junk" + "<MPAAMPAAMPAADA>" + "<NEP";
  r.feed(reinterpret_cast<const std::uint8_t*>(stream.data()), stream.size());
  Packet p;
  ASSERT_TRUE(r.next(p));
  EXPECT_EQ(text(p), "<AAAAAAAAAAAAAA>");
  ASSERT_TRUE(r.next(p));
  EXPECT_EQ(text(p), "<MPAAMPAAMPAADA>");
  EXPECT_FALSE(r.next(p)) << "an incomplete packet waits";
  const std::string rest = "POFCAFFOPDA>";
  r.feed(reinterpret_cast<const std::uint8_t*>(rest.data()), rest.size());
  ASSERT_TRUE(r.next(p));
  EXPECT_EQ(text(p), "<NEPPOFCAFFOPDA>");
  EXPECT_GT(r.dropped_bytes(), 0u);
  // random bytes never crash it, and anything it yields is framed
  std::mt19937_64 rng(4);
  for (int k = 0; k < 20000; ++k) {
    std::uint8_t b[37];
    for (auto& x : b) x = static_cast<std::uint8_t>(rng() % 3 == 0 ? '<' : rng() % 3 == 0 ? '>' : rng());
    r.feed(b, sizeof b);
    while (r.next(p)) ASSERT_TRUE(p[0] == '<' && p[15] == '>');
  }
}

TEST(FalconKinematics, InverseMatchesTheSpecsTable) {
  struct Row {
    Vec3 p;
    double deg[3];
    int enc[3];
  };
  const Row rows[] = {
      {{0, 0, 0.080}, {-11.800, -11.800, -11.800}, {-1284, -1284, -1284}},
      {{0, 0, 0.110}, {16.188, 16.188, 16.188}, {-516, -516, -516}},
      {{0, 0, 0.125}, {27.709, 27.709, 27.709}, {-200, -200, -200}},
      {{0, 0, 0.150}, {47.243, 47.243, 47.243}, {336, 336, 336}},
      {{0, 0, 0.170}, {66.756, 66.756, 66.756}, {872, 872, 872}},
      {{0.03, 0, 0.125}, {37.188, 12.530, 43.464}, {60, -617, 232}},
      {{0, 0.03, 0.125}, {12.815, 36.107, 44.237}, {-609, 30, 254}},
      {{-0.03, -0.03, 0.095}, {29.270, 30.837, -23.605}, {-157, -114, -1609}},
      {{0.03, 0.03, 0.155}, {49.728, 48.153, 78.638}, {404, 361, 1198}},
      {{0.02, -0.01, 0.140}, {49.524, 28.532, 44.945}, {399, -178, 273}},
  };
  for (const Row& r : rows) {
    Vec3 th;
    ASSERT_TRUE(inverse(r.p, th)) << r.p.transpose();
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(th[i] / kDeg, r.deg[i], 0.01) << r.p.transpose() << " arm " << i + 1;
      EXPECT_NEAR(counts_from_thigh_deg(th[i] / kDeg), r.enc[i], 1) << r.p.transpose() << " arm " << i + 1;
    }
  }
}

TEST(FalconKinematics, ForwardMatchesTheSpecsTableFromAColdStart) {
  struct Row {
    int enc[3];
    Vec3 p;
  };
  const Row rows[] = {{{0, 0, 0}, {0, 0, 0.13460}},
                      {{-200, -200, -200}, {0, 0, 0.12500}},
                      {{336, 336, 336}, {0, 0, 0.15000}},
                      {{60, -617, 232}, {0.03000, -0.00001, 0.12499}},
                      {{-157, -114, -1609}, {-0.03001, -0.03001, 0.09499}},
                      {{399, -178, 273}, {0.02002, -0.01002, 0.13999}}};
  for (const Row& r : rows) {
    Vec3 th;
    for (int i = 0; i < 3; ++i) th[i] = thigh_deg_from_counts(r.enc[i]) * kDeg;
    const FkResult fk = forward(th, Vec3(0, 0, 0.125));
    ASSERT_TRUE(fk.ok) << r.p.transpose();
    EXPECT_LT((fk.p - r.p).cwiseAbs().maxCoeff(), 1e-5) << fk.p.transpose() << " vs " << r.p.transpose();
    EXPECT_LE(fk.iterations, 10);
  }
}

TEST(FalconKinematics, CorrectedJacobianMatchesTheTableAndFiniteDifferences) {
  Mat3 J;
  ASSERT_TRUE(jacobian(Vec3(0, 0, 0.125), J));
  const double row1[3] = {3.0757, -10.2546, 13.2051}, row2[3] = {-10.4186, 2.4637, 13.2051}, row3[3] = {7.3429, 7.7909, 13.2051};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(J(0, k), row1[k], 1e-3);
    EXPECT_NEAR(J(1, k), row2[k], 1e-3);
    EXPECT_NEAR(J(2, k), row3[k], 1e-3);
  }
  ASSERT_TRUE(jacobian(Vec3(0.02, -0.01, 0.14), J));
  EXPECT_NEAR(J(1, 2), 14.8756, 1e-3);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-0.04, 0.04), uz(0.085, 0.165);
  double worst = 0;
  for (int k = 0; k < 2000; ++k) {
    const Vec3 p(u(rng), u(rng), uz(rng));
    if (!jacobian(p, J)) continue;
    for (int a = 0; a < 3; ++a) {
      Vec3 h = Vec3::Zero();
      h[a] = 1e-7;
      Vec3 tp, tm;
      ASSERT_TRUE(inverse(p + h, tp) && inverse(p - h, tm));
      worst = std::max(worst, ((tp - tm) / 2e-7 - J.col(a)).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-4);
}

TEST(FalconKinematics, ForwardOfInverseRoundTripsOverTheWorkspace) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-0.04, 0.04), uz(0.085, 0.165);
  double worst_cold = 0, worst_warm = 0;
  int n = 0, worst_iters = 0;
  for (int k = 0; k < 5000; ++k) {
    const Vec3 p(u(rng), u(rng), uz(rng));
    Vec3 th;
    if (!inverse(p, th)) continue;
    ++n;
    const FkResult cold = forward(th, Vec3(0, 0, 0.125));
    ASSERT_TRUE(cold.ok) << p.transpose();
    worst_cold = std::max(worst_cold, (cold.p - p).norm());
    worst_iters = std::max(worst_iters, cold.iterations);
    const FkResult warm = forward(th, p + Vec3(1e-4, -1e-4, 5e-5));
    ASSERT_TRUE(warm.ok);
    worst_warm = std::max(worst_warm, (warm.p - p).norm());
  }
  EXPECT_GT(n, 4000);
  EXPECT_LT(worst_cold, 1e-9);
  EXPECT_LT(worst_warm, 1e-9);
  EXPECT_LE(worst_iters, 12);
}

TEST(FalconKinematics, ColdStartForwardRecoversEveryPointOfTheWholeWorkspaceIncludingTheFarCorners) {
  // GIVEN a 2 mm grid over the whole ±60 mm × [75, 175] mm box (HDAL's), kept where the model
  // reaches on the device's branch (in_workspace) WHEN each point goes IK → angles → FK from the
  // cold start THEN every one comes back to < 1 µm, and the far corners needed the fallback seeds
  int n = 0, far = 0, fallbacks = 0, far_fallbacks = 0;
  double worst = 0;
  Vec3 worst_at = Vec3::Zero();
  for (int i = 0; i <= 60; ++i)
    for (int j = 0; j <= 60; ++j)
      for (int k = 0; k <= 50; ++k) {
        const Vec3 p(-0.060 + 0.002 * i, -0.060 + 0.002 * j, 0.075 + 0.002 * k);
        Vec3 th;
        if (!inverse(p, th) || !in_workspace(p)) continue;
        ++n;
        const bool corner = std::abs(p.x()) >= 0.05 && std::abs(p.y()) >= 0.05;
        far += corner;
        const FkResult fk = forward(th, Vec3(0, 0, 0.125));
        ASSERT_TRUE(fk.ok) << "cold-start FK failed at " << p.transpose() << " after " << fk.seeds_tried << " seeds";
        fallbacks += fk.fallback;
        far_fallbacks += fk.fallback && corner;
        if ((fk.p - p).norm() > worst) worst = (fk.p - p).norm(), worst_at = p;
      }
  EXPECT_GT(n, 150000) << "the sweep must cover the reachable box";
  EXPECT_GT(far, 500) << "the sweep must reach the far corners";
  EXPECT_LT(worst, 1e-6) << "at " << worst_at.transpose();
  EXPECT_GT(far_fallbacks, 0) << "no corner needed the fallback seeds: the test no longer exercises them";
  EXPECT_LT(fallbacks, n / 100) << "the fallback is for the corners, not the common case";
}

TEST(FalconKinematics, FarCornersThePlainSolveMissesAreFoundByTheFallbackSeeds) {
  // GIVEN far corners where Newton from the centre leaves the reach (−60, −60, 109 mm) or lands
  // on the mirror branch beyond the singular surface (54, 60, 150 mm: same angles, 37 mm away)
  // WHEN FK runs cold THEN the fallback seeds find the point itself
  for (const Vec3& p : {Vec3(-0.060, -0.060, 0.109), Vec3(0.054, 0.060, 0.150)}) {
    Vec3 th;
    ASSERT_TRUE(inverse(p, th) && in_workspace(p)) << p.transpose();
    const FkResult fk = forward(th, Vec3(0, 0, 0.125));
    ASSERT_TRUE(fk.ok) << p.transpose();
    EXPECT_TRUE(fk.fallback) << p.transpose();
    EXPECT_LT((fk.p - p).norm(), 1e-6) << fk.p.transpose();
  }
  // the mirror twin and a point just beyond the singular surface are outside the workspace
  EXPECT_FALSE(in_workspace(Vec3(0.0713501, 0.0775181, 0.122621)));
  EXPECT_FALSE(in_workspace(Vec3(-0.058, -0.042, 0.151667)));
}

TEST(FalconKinematics, AnglesOutOfReachFailAfterABoundedNumberOfFallbackSolves) {
  // GIVEN thigh angles no grip position has (a garbled reply) WHEN FK runs cold THEN it reports
  // the failure after the nearest 24 seeds, not all of them (the I/O thread must not stall)
  const FkResult fk = forward(Vec3(2.8, -1.2, 2.9), Vec3(0, 0, 0.125));
  EXPECT_FALSE(fk.ok);
  EXPECT_TRUE(fk.fallback);
  EXPECT_EQ(fk.seeds_tried, 24);
}

TEST(FalconKinematics, ForceToCommandsAsTheTableWithProportionalScaling) {
  const ForceToCommand cfg{10000.0, 100.0};  // the table's forces go up to 20 N: no software limit here
  struct Row {
    Vec3 p, F;
    std::array<int, 3> cmd;
  };
  const Row rows[] = {{{0, 0, 0.125}, {0, 0, -1}, {252, 252, 252}},       {{0, 0, 0.125}, {1, 0, 0}, {-179, 606, -427}},
                      {{0, 0, 0.125}, {0, 1, 0}, {596, -143, -453}},      {{0, 0, 0.125}, {10, 0, -10}, {351, 4095, -833}},
                      {{0, 0, 0.125}, {0, 0, -20}, {4095, 4095, 4095}},   {{0.02, -0.01, 0.14}, {1, 0, 0}, {-185, 585, -473}},
                      {{0.02, -0.01, 0.14}, {0, 0, -1}, {141, 367, 205}}, {{0.02, -0.01, 0.14}, {0, 0, -20}, {1568, 4095, 2283}}};
  for (const Row& r : rows) {
    std::array<int, 3> c;
    ASSERT_TRUE(motor_commands(r.p, r.F, cfg, c));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(c[i], r.cmd[i], 1) << r.F.transpose() << " motor " << i + 1;
  }
  // the simulated device's inverse: unscaled commands give the force back
  std::array<int, 3> c;
  ASSERT_TRUE(motor_commands(Vec3(0, 0, 0.125), Vec3(1, 0.5, -2), cfg, c));
  EXPECT_LT((force_from_commands(Vec3(0, 0, 0.125), c, 10000.0) - Vec3(1, 0.5, -2)).norm(), 0.01);
  // the 8 N default limit, and NaN never reaches the motors
  ASSERT_TRUE(motor_commands(Vec3(0, 0, 0.125), Vec3(0, 0, -12), ForceToCommand{}, c));
  EXPECT_NEAR(c[0], 8 * 252.4, 3);
  ASSERT_TRUE(motor_commands(Vec3(0, 0, 0.125), Vec3(NAN, 0, 0), ForceToCommand{}, c));
  EXPECT_EQ(c, (std::array<int, 3>{0, 0, 0}));
  EXPECT_FALSE(motor_commands(Vec3(0.2, 0.2, 0.3), Vec3(1, 0, 0), ForceToCommand{}, c)) << "out of reach";
  EXPECT_EQ(c, (std::array<int, 3>{0, 0, 0}));
}

}  // namespace
}  // namespace pcnl::falcon
