// Signed distance fields as the box holds them (specs/imaging-anatomy.md §4.3): one grid
// (Grid3, LPS mm), up to 32 fields on its nodes, each float32 or int16 fixed point (LSB 2⁻⁹ mm:
// ±64 mm ≥ D_max), and the rounding that made it: `floor` stores a value ≤ the true one (int16:
// ⌊φ / LSB⌋; f32: the largest float ≤ φ), so every bound computed from it stays a lower bound
// (§4.2); `nearest` is for display fields only. The safety field ψ = min over obstacle classes
// of (φ_c − m_c) folds the margins in, is still 1-Lipschitz, and is always floor-rounded: the
// tick reads one field. Building a field from non-finite values is refused (SdfError).
//
// int16 saturates at −32768 LSB (−64 mm) below: a node that deep inside a structure reads less
// deep than it is, which cannot lift a clearance above 0 (its cell and its neighbours' are
// inside too: φ is 1-Lipschitz and ‖h‖ ≪ 64 mm).
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "src/anatomy/edt.hpp"
#include "src/anatomy/grid.hpp"

namespace pcnl::anatomy {

enum class Encoding : std::uint8_t { f32 = 0, int16 = 1 };
enum class Rounding : std::uint8_t { nearest = 0, floor = 1 };
/// What a field is for (the label table's roles, §3, plus the folded safety field ψ).
enum class FieldRole : std::uint8_t { obstacle = 0, target = 1, entry = 2, traversed = 3, safety = 4 };

inline constexpr double kInt16Lsb = 1.0 / 512.0;  ///< [mm] 2⁻⁹
inline constexpr std::size_t kMaxFieldName = 31;  ///< bytes (the file's name[32] keeps a NUL)
inline constexpr int kMaxFields = 32;

/// Refused fields and files; what() = "FILE: message" for a file, "field NAME: message" else.
class SdfError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SdfField {
  std::string name;               ///< ≤ kMaxFieldName bytes
  std::uint8_t tissue_class = 0;  ///< the label table's class number (§3), kept for the report
  FieldRole role = FieldRole::obstacle;
  Encoding encoding = Encoding::int16;
  Rounding rounding = Rounding::floor;
  double lsb = kInt16Lsb;  ///< [mm] per int16 step (stored as f32: 2⁻⁹ is exact); 1 for f32
  double margin_mm = 0.0;  ///< [mm] margin folded into the values (ψ: the largest m_c; else 0)
  std::vector<float> f32;            ///< [mm] nodes, i fastest (encoding f32)
  std::vector<std::int16_t> i16;     ///< [LSB] nodes, i fastest (encoding int16)

  std::size_t nodes() const { return encoding == Encoding::f32 ? f32.size() : i16.size(); }
  /// [mm] the stored value at node i.
  double value(std::size_t i) const { return encoding == Encoding::f32 ? double(f32[i]) : double(i16[i]) * lsb; }
};

struct Sdf {
  Grid3 grid;                   ///< the nodes (the ROI's crop), LPS mm
  std::uint64_t input_hash = 0;  ///< FNV-1a 64 of the input files (scenario order) and the label table
  double clamp_mm = 0.0;         ///< [mm] D_max of the transform
  EdtAlgorithm algorithm = EdtAlgorithm::felzenszwalb_double;
  std::vector<SdfField> fields;

  /// [mm] ½‖h‖: a cell lies in the ball of this radius about its centre.
  double half_diagonal() const { return 0.5 * grid.spacing().norm(); }
  /// The field's index, or −1.
  int find(std::string_view name) const;
};

/// Stores φ [mm] (one value per node) with the encoding and rounding. Throws SdfError for a
/// non-finite value or a name longer than kMaxFieldName.
SdfField make_field(std::string name, const std::vector<double>& phi, Encoding encoding,
                    Rounding rounding = Rounding::floor);

/// ψ(v) = min_c (φ_c(v) − m_c) in double; phis[c] and margins[c] pair up, every φ_c of one size.
/// Throws SdfError for no field, mismatched sizes or a non-finite margin.
std::vector<double> safety_values(const std::vector<const std::vector<double>*>& phis, const std::vector<double>& margins);

/// ψ as a field: role safety, floor-rounded, margin_mm = the largest m_c.
SdfField safety_field(std::string name, const std::vector<const std::vector<double>*>& phis,
                      const std::vector<double>& margins, Encoding encoding);

/// The largest float ≤ x (x finite).
float floor_to_float(double x);

}  // namespace pcnl::anatomy
