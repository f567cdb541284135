// pcnl-anatomy's output: the import report (text for people, JSON for scripts) and the probe
// of a point in an SDF file. Lengths in mm, points in LPS unless said otherwise.
#pragma once

#include <string>

#include "src/anatomy/label_table.hpp"
#include "src/anatomy/sdf.hpp"
#include "tools/imaging/import.hpp"

namespace pcnl::anatomy_tool {

std::string import_text(const anatomy::LabelTable& table, const imaging::ImportResult& r, const std::string& out);
std::string import_json(const anatomy::LabelTable& table, const imaging::ImportResult& r, const std::string& out);

/// The fields of `sdf` at p_LPS [mm]; `typed` is what was typed (RAS when `ras`).
std::string probe_text(const anatomy::Sdf& sdf, const anatomy::Vec3& p_lps, const anatomy::Vec3& typed, bool ras);
std::string probe_json(const anatomy::Sdf& sdf, const anatomy::Vec3& p_lps, const anatomy::Vec3& typed, bool ras);

}  // namespace pcnl::anatomy_tool
