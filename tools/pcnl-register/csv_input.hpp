// pcnl-register's input files: the recorded flange poses (x_mm,y_mm,z_mm,alpha_deg,beta_deg,
// gamma_deg), joint records (time_s,q1_deg,…,q6_deg), named points (name,x_mm,y_mm,z_mm) and
// fiducial touches (fiducial,q1_deg,…,q6_deg) as CSV with exactly that header. Blank lines and lines starting with '#' are skipped; fields may
// carry spaces around them. Every bad input — a missing file, a wrong header, a missing or extra
// field, a bad or out-of-range number, an empty or repeated name, more rows than the solver
// holds — throws InputError "FILE:LINE:COL: what was expected, found what"; nothing is solved.
#pragma once

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcnl::register_tool {

/// Bad input (exit status 2); the message starts with file:line:column.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One numeric row with where it came from.
template <std::size_t N>
struct Row {
  std::array<double, N> v{};
  int line = 0;
};

/// A flange pose as the Meca500 reports it: {x, y, z [mm], α, β, γ [deg]}.
using PoseRow = Row<6>;
/// {time [s], q1 … q6 [deg]}.
using JointRow = Row<7>;

struct NamedPoint {
  std::string name;
  std::array<double, 3> mm{};
  int line = 0;
};

inline constexpr const char* kPoseHeader = "x_mm,y_mm,z_mm,alpha_deg,beta_deg,gamma_deg";
inline constexpr const char* kJointHeader = "time_s,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg";
inline constexpr const char* kPointHeader = "name,x_mm,y_mm,z_mm";
inline constexpr const char* kTouchHeader = "fiducial,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg";

/// One fiducial touch: the fiducial's name and the averaged still joints [deg].
struct TouchRow {
  std::string fiducial;
  std::array<double, 6> q_deg{};
  int line = 0;
  int column = 1;  ///< of the name
};

/// Positions within ±2000 mm, angles within ±360 deg; at most `max_rows` rows.
std::vector<PoseRow> read_poses(const std::string& path, int max_rows);
/// Times ≥ 0 s, joints within ±36000 deg (the calibration file's range); at most `max_rows` rows.
std::vector<JointRow> read_joints(const std::string& path, int max_rows);
/// Names 1–47 bytes without a comma, each once; coordinates within ±2000 mm; at most `max_rows`.
std::vector<NamedPoint> read_points(const std::string& path, int max_rows);
/// Names 1–47 bytes without a comma, each once; joints within ±36000 deg; at most `max_rows`.
std::vector<TouchRow> read_touches(const std::string& path, int max_rows);

}  // namespace pcnl::register_tool
