// The imaging half of a scenario (specs/imaging-anatomy.md §3), internal to scenario.cpp.
//
// A scenario with [imaging] is in the image frame and names its anatomy as a label table:
// imaged [[structure]]s (label / segment / segment_id / file in place of `shape`; the table is
// src/anatomy/label_table.hpp's) and the SDF file `pcnl-anatomy import` built from them. The box
// reads only that file, never a labelmap: the file's header carries the FNV-1a of the canonical
// label table and of the input files, which must equal the hash of this scenario's table and its
// [imaging.fnv1a] pins (a pin for every file read is required), so that fields built from other
// images or another table are refused. Then:
//   - each imaged structure gets its field: the one named like it, else its class's of its role
//     (a traversed structure may have none; a target or the entry surface must have one);
//     obstacles are guarded through ψ, the file's one safety field;
//   - [[target]] from_structure = "NAME" | "NAME#k" (k-th largest 26-connected component), point =
//     "centroid" (stones' default) | "deepest" (calyces' default) | "component:N"'s centroid,
//     approach = "infundibulum" (from the point toward the deepest point of the collecting
//     system's obstacle field: the pelvis, not its label's centroid, which a ureter in the same
//     label pulls caudally) or approach_axis = [x, y, z]; src/anatomy/targets.hpp computes them;
//   - [entry_patch] from_structure (the entry structure), center_mm, radius_mm: the SkinPatch is
//     fitted on that field's zero set; [skin] then holds only the mechanics (stiffness,
//     max_stretch, max_entry_angle); [[entry]] positions are moved onto the skin and must lie in
//     the patch;
//   - every target and entry must be clear of ψ (c_lo ≥ the tool's radius: the margins are in
//     ψ) as of the convex obstacles; the checks run after the RAS → LPS turn, in LPS, and fail at
//     the key that gave the point.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "src/anatomy/label_table.hpp"
#include "src/config/toml_table.hpp"
#include "src/plan/scenario.hpp"

namespace pcnl::plan::detail {

struct PendingTarget {
  std::size_t index = 0;  ///< into Scenario::targets
  config::TomlTable table;
  std::string from;       ///< from_structure ("" = a typed position_mm)
  std::string point;      ///< centroid | deepest | component:N
  bool infundibulum = false;
};

struct PendingEntry {
  std::size_t index = 0;  ///< into Scenario::entries
  config::TomlTable table;
};

struct ImagingRead {
  bool present = false;
  anatomy::LabelTable table;
  std::size_t next_structure = 0;   ///< the next imaged structure read_structures takes
  std::optional<config::TomlTable> patch;  ///< [entry_patch]
  std::string patch_from;
  Vec3 patch_center = Vec3::Zero();  ///< [m] typed convention until the RAS → LPS turn
  double patch_radius = 0.0;         ///< [m]
  std::vector<PendingTarget> targets;
  std::vector<PendingEntry> entries;
};

/// [imaging] and the imaged [[structure]]s (margins from s, in metres), before read_structures.
void read_label_table(const config::TomlDocument& doc, config::TomlTable& root, const Scenario& s, ImagingRead& im);

/// The next imaged structure as a Structure (file order, as read_structures meets them).
Structure next_imaged_structure(ImagingRead& im);

/// [entry_patch]: from_structure, center_mm, radius_mm.
void read_entry_patch(config::TomlTable t, ImagingRead& im);

/// After the RAS → LPS turn: loads and checks the SDF file, binds the fields, fits the entry
/// patch, puts the entries on the skin, derives the targets, and checks every point against ψ.
void resolve_imaging(Scenario& s, ImagingRead& im);

/// The imaging part of the scenario hash's canonical text.
std::string imaging_hash_text(const Scenario& s);

}  // namespace pcnl::plan::detail
