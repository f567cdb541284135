// Rigid transforms of specs/registration.md §1: T_A←B = (R, t) maps B coordinates to A
// (p_A = R·p_B + t). Their TOML storage — exactly one of `rotation` (row-major 3×3) or
// `quaternion_wxyz`, plus `translation_mm` — is refused, naming file, key and value, when not
// finite, not orthonormal (max|RᵀR − I| > 1e-6), a mirror (det R < 0) or a quaternion off unit
// length (| |q| − 1 | > 1e-6); what passes is projected onto the nearest rotation (SVD polar; a
// matrix already orthonormal to rounding is kept bit for bit) or normalised, so a 9-digit matrix
// from another program is accepted and used as a true rotation.
// Writers emit 17 significant digits (the matrix round-trips exactly) and quaternions with w ≥ 0.
// Image coordinates declare LPS or RAS per file (no default); inside the program they are LPS.
// Euler angles exist only at the Meca500 interface (mobile XYZ, mm/deg), converted here to SI.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "src/config/toml_table.hpp"
#include "src/kinematics/types.hpp"
#include "src/reg/rigid.hpp"

namespace pcnl::reg {

/// The tolerance of the stored rotations: max|RᵀR − I| and | |q| − 1 |.
inline constexpr double kRotationTolerance = 1e-6;

/// max_ij |(RᵀR − I)_ij|.
double orthonormality_error(const Mat3& r);
/// The rotation nearest `m` in the Frobenius norm (SVD polar: U·diag(1, 1, det UVᵀ)·Vᵀ).
Mat3 nearest_rotation(const Mat3& m);

enum class Convention { lps, ras };
const char* name(Convention c);  ///< "LPS", "RAS"
/// F = diag(−1, −1, 1): p_LPS = F·p_RAS (its own inverse; a 180° turn about superior).
Mat3 lps_from_ras();
/// A point declared in `c`, in LPS.
Vec3 to_lps(const Vec3& p, Convention c);
/// T_base←LPS from a T_base←image whose image side is declared in `c` (RAS: T·F).
Rigid base_from_lps(const Rigid& base_from_image, Convention c);
/// A transform between two image frames declared in `c`, in LPS (RAS: F·T·F).
Rigid lps_between_images(const Rigid& t, Convention c);

/// `key = "LPS" | "RAS"`. Every file carrying image coordinates declares it: a missing key is
/// refused ("missing key; expected \"LPS\" or \"RAS\" …"), as is any other value.
Convention read_convention(config::TomlTable& t, std::string_view key = "convention");

/// The transform stored in table `t` (keys rotation | quaternion_wxyz, translation_mm); throws
/// config::ConfigError naming the file, the key and the offending value.
Rigid read_transform(config::TomlTable& t);

enum class RotationStorage { matrix, quaternion };
/// The TOML lines of `t` (`rotation = …` or `quaternion_wxyz = …`, then `translation_mm = …`),
/// every number with 17 significant digits.
std::string transform_toml(const Rigid& t, RotationStorage storage);
/// `v` as "%.17g": the shortest text that always reads back as the same double.
std::string exact_number(double v);
/// "[a, b, c]" of exact_number()s.
std::string exact_vector(const double* v, int n);

/// The Meca500's mobile XYZ Euler angles [rad]: R = Rx(α)·Ry(β)·Rz(γ).
Mat3 mobile_xyz(double alpha, double beta, double gamma);
/// A Meca500 pose `{x, y, z [mm], α, β, γ [deg]}` (as GetRtCartPos reports the flange) as (R, p) in SI.
Rigid meca_pose(const std::array<double, 6>& pose_mm_deg);

}  // namespace pcnl::reg
