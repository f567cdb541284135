#include "src/anatomy/sdf.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pcnl::anatomy {

namespace {

std::int16_t to_int16(double x, Rounding r) {
  const double q = r == Rounding::floor ? std::floor(x / kInt16Lsb) : std::round(x / kInt16Lsb);  // ÷2⁻⁹: exact
  return static_cast<std::int16_t>(std::clamp(q, -32768.0, 32767.0));
}

}  // namespace

int Sdf::find(std::string_view name) const {
  for (std::size_t i = 0; i < fields.size(); ++i)
    if (fields[i].name == name) return static_cast<int>(i);
  return -1;
}

float floor_to_float(double x) {
  float f = static_cast<float>(x);
  if (double(f) > x) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

SdfField make_field(std::string name, const std::vector<double>& phi, Encoding encoding, Rounding rounding) {
  if (name.size() > kMaxFieldName) {
    throw SdfError("field " + name + ": name of " + std::to_string(name.size()) + " bytes, at most " +
                   std::to_string(kMaxFieldName));
  }
  SdfField f;
  f.name = std::move(name);
  f.encoding = encoding;
  f.rounding = rounding;
  f.lsb = encoding == Encoding::f32 ? 1.0 : kInt16Lsb;
  for (std::size_t i = 0; i < phi.size(); ++i) {
    if (!std::isfinite(phi[i])) {
      throw SdfError("field " + f.name + ": node " + std::to_string(i) + ": non-finite value " + std::to_string(phi[i]) +
                     " (clamp the transform)");
    }
  }
  if (encoding == Encoding::f32) {
    f.f32.resize(phi.size());
    for (std::size_t i = 0; i < phi.size(); ++i) {
      f.f32[i] = rounding == Rounding::floor ? floor_to_float(phi[i]) : static_cast<float>(phi[i]);
    }
  } else {
    f.i16.resize(phi.size());
    for (std::size_t i = 0; i < phi.size(); ++i) f.i16[i] = to_int16(phi[i], rounding);
  }
  return f;
}

std::vector<double> safety_values(const std::vector<const std::vector<double>*>& phis, const std::vector<double>& margins) {
  if (phis.empty() || phis.size() != margins.size()) {
    throw SdfError("safety field: " + std::to_string(phis.size()) + " fields and " + std::to_string(margins.size()) +
                   " margins, expected as many of each and at least one");
  }
  std::vector<double> psi(phis[0]->size(), std::numeric_limits<double>::infinity());
  for (std::size_t c = 0; c < phis.size(); ++c) {
    if (phis[c]->size() != psi.size()) {
      throw SdfError("safety field: field " + std::to_string(c) + " has " + std::to_string(phis[c]->size()) +
                     " nodes, expected " + std::to_string(psi.size()));
    }
    if (!std::isfinite(margins[c])) throw SdfError("safety field: margin " + std::to_string(c) + " is not finite");
    const std::vector<double>& phi = *phis[c];
    for (std::size_t i = 0; i < psi.size(); ++i) psi[i] = std::fmin(psi[i], phi[i] - margins[c]);
  }
  return psi;
}

SdfField safety_field(std::string name, const std::vector<const std::vector<double>*>& phis,
                      const std::vector<double>& margins, Encoding encoding) {
  SdfField f = make_field(std::move(name), safety_values(phis, margins), encoding, Rounding::floor);
  f.role = FieldRole::safety;
  f.margin_mm = *std::max_element(margins.begin(), margins.end());
  return f;
}

}  // namespace pcnl::anatomy
