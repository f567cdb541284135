// Transform storage of specs/registration.md §1: validation naming file and key, projection onto
// the nearest rotation, the exact 17-digit writer, LPS/RAS, and the Meca500's mobile XYZ Euler pose.
#include <cmath>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "src/config/toml_table.hpp"
#include "src/kinematics/chain.hpp"
#include "src/meca500/robot_model.hpp"
#include "src/reg/transform.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::reg {
namespace {

using ::testing::HasSubstr;

Rigid read_text(const std::string& text, const std::string& name = "reg.toml") {
  const auto doc = config::TomlDocument::parse_string(text, name);
  config::TomlTable root = config::TomlTable::root(doc);
  config::TomlTable t = root.table("base_from_image");
  Rigid r = read_transform(t);
  t.finish();
  return r;
}

config::ConfigError error_of(const std::string& text) {
  try {
    read_text(text);
  } catch (const config::ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return config::ConfigError("", "", 0, 0, "");
}

Rigid some_transform() {
  const Mat3 r = Eigen::AngleAxisd(0.7, Vec3(1, -2, 0.5).normalized()).toRotationMatrix();
  return {r, Vec3(0.1234, -0.0456, 0.3)};
}

TEST(TransformFile, ARotationWrittenAndReadBackIsBitIdentical) {
  // GIVEN a transform  WHEN written as a matrix with 17 digits and read back
  const Rigid t = some_transform();
  const Rigid back = read_text("[base_from_image]\n" + transform_toml(t, RotationStorage::matrix));
  // THEN the rotation is the same double for double (orthonormal to rounding: not re-projected)
  EXPECT_EQ(back.rotation, t.rotation);
  EXPECT_LT((back.translation - t.translation).norm(), 1e-17);
}

TEST(TransformFile, QuaternionsAreWrittenWithWNonNegative) {
  // GIVEN a rotation of 300° (its Eigen quaternion has w < 0)
  const Rigid t{Eigen::AngleAxisd(kin::deg_to_rad(300), Vec3::UnitZ()).toRotationMatrix(), Vec3::Zero()};
  const std::string text = transform_toml(t, RotationStorage::quaternion);
  // THEN the file holds w ≥ 0, and reads back as the same rotation
  EXPECT_THAT(text, HasSubstr("quaternion_wxyz = [0.86602540378443"));
  EXPECT_LT((read_text("[base_from_image]\n" + text).rotation - t.rotation).norm(), 1e-15);
}

TEST(TransformFile, ANineDigitRotationIsAcceptedAndProjected) {
  // GIVEN a rotation rounded to 9 digits (orthonormal within 1e-9)
  const Rigid r = read_text(
      "[base_from_image]\nrotation = [[0.866025404, -0.5, 0], [0.5, 0.866025404, 0], [0, 0, 1]]\ntranslation_mm = [1, 2, 3]\n");
  // THEN it is used as a true rotation and the translation is in metres
  EXPECT_LT(orthonormality_error(r.rotation), 1e-15);
  EXPECT_NEAR(r.rotation.determinant(), 1.0, 1e-15);
  EXPECT_LT((r.translation - Vec3(0.001, 0.002, 0.003)).norm(), 1e-18);
}

TEST(TransformFile, AScaledRotationIsRefusedNamingFileAndKey) {
  // GIVEN the identity scaled by 1.001
  const auto e =
      error_of("[base_from_image]\nrotation = [[1.001, 0, 0], [0, 1.001, 0], [0, 0, 1.001]]\ntranslation_mm = [0, 0, 0]\n");
  // THEN refused at base_from_image.rotation of reg.toml, quoting max|RᵀR − I|
  EXPECT_EQ(e.file(), "reg.toml");
  EXPECT_EQ(e.key(), "base_from_image.rotation");
  EXPECT_THAT(e.detail(), HasSubstr("max|RᵀR − I| = 0.002001"));
  EXPECT_EQ(e.line(), 2);
}

TEST(TransformFile, AMirrorIsRefused) {
  // GIVEN an orthonormal matrix with det −1 (one axis flipped)
  const auto e = error_of("[base_from_image]\nrotation = [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]\ntranslation_mm = [0, 0, 0]\n");
  // THEN refused as a mirror
  EXPECT_EQ(e.key(), "base_from_image.rotation");
  EXPECT_THAT(e.detail(), HasSubstr("det R = -1, a mirror"));
}

TEST(TransformFile, AQuaternionOfNormOnePointZeroOneIsRefused) {
  // GIVEN q = (1.01, 0, 0, 0)
  const auto e = error_of("[base_from_image]\nquaternion_wxyz = [1.01, 0, 0, 0]\ntranslation_mm = [0, 0, 0]\n");
  // THEN refused at the key, quoting |q|
  EXPECT_EQ(e.file(), "reg.toml");
  EXPECT_EQ(e.key(), "base_from_image.quaternion_wxyz");
  EXPECT_THAT(e.detail(), HasSubstr("|q| = 1.01"));
}

TEST(TransformFile, BothOrNeitherRotationKeyIsRefused) {
  // GIVEN both rotation forms, then none  THEN each refused, saying exactly one is expected
  EXPECT_THAT(error_of("[base_from_image]\nrotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\nquaternion_wxyz = [1, 0, 0, 0]\n"
                       "translation_mm = [0, 0, 0]\n")
                  .detail(),
              HasSubstr("exactly one of rotation or quaternion_wxyz"));
  EXPECT_THAT(error_of("[base_from_image]\ntranslation_mm = [0, 0, 0]\n").detail(), HasSubstr("missing key"));
}

TEST(TransformFile, ANanElementIsRefused) {
  // GIVEN a NaN in the rotation  THEN refused as not finite, at the key
  const auto e = error_of("[base_from_image]\nrotation = [[nan, 0, 0], [0, 1, 0], [0, 0, 1]]\ntranslation_mm = [0, 0, 0]\n");
  EXPECT_EQ(e.key(), "base_from_image.rotation");
  EXPECT_THAT(e.detail(), HasSubstr("expected a finite number"));
}

Convention convention_of(const std::string& text) {
  const auto doc = config::TomlDocument::parse_string(text, "fiducials.toml");
  config::TomlTable root = config::TomlTable::root(doc);
  return read_convention(root);
}

TEST(Convention, AFileWithoutItsConventionIsRefused) {
  // GIVEN image coordinates without `convention`  THEN refused at the key, no default
  try {
    convention_of("name = \"x\"\n");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.file(), "fiducials.toml");
    EXPECT_EQ(e.key(), "convention");
    EXPECT_THAT(e.detail(), HasSubstr("missing key; expected \"LPS\" or \"RAS\""));
  }
  EXPECT_EQ(convention_of("convention = \"RAS\"\n"), Convention::ras);
  EXPECT_THROW(convention_of("convention = \"ras\"\n"), config::ConfigError);
}

TEST(Convention, TheSameFiducialsInRasAndLpsGiveOneBaseFromLps) {
  // GIVEN a true T_base←LPS and a point declared once in LPS, once in RAS
  const Rigid base_from_lps_true = some_transform();
  const Rigid base_from_ras = base_from_lps_true * Rigid{lps_from_ras(), Vec3::Zero()};
  const Vec3 p_lps(0.03, -0.02, 0.1);
  const Vec3 p_ras = lps_from_ras() * p_lps;
  // THEN both map to the same base point, and T_base←RAS·F is T_base←LPS
  EXPECT_LT((base_from_lps_true(to_lps(p_lps, Convention::lps)) - base_from_ras(p_ras)).norm(), 1e-15);
  EXPECT_LT((base_from_lps_true(to_lps(p_ras, Convention::ras)) - base_from_ras(p_ras)).norm(), 1e-15);
  const Rigid back = base_from_lps(base_from_ras, Convention::ras);
  EXPECT_LT((back.rotation - base_from_lps_true.rotation).norm(), 1e-15);
  EXPECT_LT((back.translation - base_from_lps_true.translation).norm(), 1e-15);
  // F is a rotation (180° about superior), its own inverse
  EXPECT_EQ(lps_from_ras().determinant(), 1.0);
  EXPECT_EQ(Mat3(lps_from_ras() * lps_from_ras()), Mat3::Identity());
}

TEST(Convention, ATransformBetweenTwoRasFramesBecomesFTF) {
  // GIVEN a transform between two RAS image frames  THEN in LPS it maps F·p to F·T(p)
  const Rigid t = some_transform();
  const Rigid l = lps_between_images(t, Convention::ras);
  const Vec3 p(0.01, 0.02, 0.03);
  EXPECT_LT((l(lps_from_ras() * p) - lps_from_ras() * t(p)).norm(), 1e-15);
}

TEST(MecaPose, MobileXyzIsRxRyRz) {
  // GIVEN α, β, γ = 10°, 20°, 30°  THEN the rotation has the closed-form entries of Rx·Ry·Rz
  const double a = kin::deg_to_rad(10), b = kin::deg_to_rad(20), g = kin::deg_to_rad(30);
  const Rigid p = meca_pose({100, -50, 250, 10, 20, 30});
  EXPECT_NEAR(p.rotation(0, 2), std::sin(b), 1e-15);
  EXPECT_NEAR(p.rotation(1, 2), -std::sin(a) * std::cos(b), 1e-15);
  EXPECT_NEAR(p.rotation(2, 2), std::cos(a) * std::cos(b), 1e-15);
  EXPECT_NEAR(p.rotation(0, 1), -std::cos(b) * std::sin(g), 1e-15);
  EXPECT_NEAR(p.rotation(0, 0), std::cos(b) * std::cos(g), 1e-15);
  EXPECT_LT((p.translation - Vec3(0.1, -0.05, 0.25)).norm(), 1e-17);
}

TEST(MecaPose, TheEmulatorsReportedPoseIsOurFlangeTurnedAboutZ) {
  // GIVEN random joints, the emulator's flange pose [mm, deg] (its table has θ6 offset 180°) and
  // our chain's FK (offset 0): R_flange←FRF = diag(−1, −1, 1), same origin (spec §1)
  const kin::Chain chain(pcnl::testing::robot_config().chain);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-80.0, 80.0);
  for (int k = 0; k < 20; ++k) {
    meca500::Joints6 qd{};
    kin::Joints q;
    for (int i = 0; i < 6; ++i) qd[static_cast<std::size_t>(i)] = u(rng), q[i] = kin::deg_to_rad(qd[static_cast<std::size_t>(i)]);
    double pose[6];
    meca500::flange_pose(qd, pose);
    kin::ChainState s;
    chain.forward(q, 0.0, s);
    // WHEN the reported pose is converted to (R, p)  THEN it is T_base←flange · Rz(180°)
    const Rigid frf = meca_pose({pose[0], pose[1], pose[2], pose[3], pose[4], pose[5]});
    EXPECT_LT((frf.rotation - s.flange_rotation * Vec3(-1, -1, 1).asDiagonal()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((frf.translation - s.flange_position).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace pcnl::reg
