// The label table of specs/imaging-anatomy.md §3: which voxels of which labelmap (or mask file)
// make each imaged structure, its tissue class, role and margin, and the [imaging] section that
// names the files. Read from a scenario (the scenario loader calls read_label_table) or from a
// file of its own (`pcnl-anatomy import --labels FILE`). Pure parsing: no image file is opened
// here (the importer, tools/imaging/import.hpp, reads them and checks what only the voxels can
// tell: unmapped values, empty segments, overlaps, the grid).
//
// An imaged [[structure]] names its voxels in place of `shape`, with exactly one selector:
//   label = 0…65535 [layer = 0…255]   a value of a plain labelmap (layer: of a layered .seg.nrrd)
//   segment = "NAME"                    a Slicer segment by SegmentN_Name (exact, case-sensitive)
//   segment_id = "ID"                   … or by SegmentN_ID (when names repeat)
//   file = "MASK"                       a mask (non-zero = inside): a labelmap file, or a closed
//                                       STL/OBJ surface (mesh_space = "LPS" | "RAS" when the file
//                                       has no SPACE=)
// plus `labelmap = "…"` (which of [imaging] labelmaps; required when there are several), `name`
// (unique, ≤ 31 bytes: it may name an SDF field), `class` (tissue.hpp), `role` (default
// default_role(class)), `margin_mm` (default [margins_mm] of the class; 0 for classes without a
// margin key). Relative paths are resolved against the table file's folder.
//
// A standalone label table holds [imaging] (optional), [margins_mm] (optional: every key has a
// default, see kDefaultMarginsMm), [frame] (optional, name = "image", convention) and imaged
// [[structure]]s; anything else is refused, and so is a convex structure (shape = …): in a file
// that only feeds the importer it would be dropped silently. A scenario file (it has [scenario])
// read as a label table skips its convex structures and other tables (the scenario loader checks
// them) and needs the four [margins_mm] keys, as src/plan/scenario.cpp does.
//
// Every refusal is a config::ConfigError "file:line:col: key: expected …, found …"; nothing is
// returned. Margins are in mm here (the scenario stores metres).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "src/anatomy/tissue.hpp"
#include "src/config/toml_table.hpp"

namespace pcnl::anatomy {

/// Which voxels make a structure: exactly one of label / segment / segment_id / file.
struct LabelSelector {
  enum class Kind : std::uint8_t { label, segment, segment_id, file };
  Kind kind = Kind::label;
  int label = 0;           ///< Kind::label: the value 0…65535
  int layer = -1;          ///< Kind::label: layer of a layered .seg.nrrd, −1 any layer
  std::string segment;     ///< Kind::segment: SegmentN_Name; Kind::segment_id: SegmentN_ID
  std::string file;        ///< Kind::file: the mask file, resolved against the table's folder
  std::string labelmap;    ///< label/segment kinds: which of [imaging] labelmaps (resolved), "" = the only one
  std::string mesh_space;  ///< Kind::file: "LPS", "RAS" or "" (an STL/OBJ must then say SPACE=)
};

struct ImagedStructure {
  std::string name;
  TissueClass tissue = TissueClass::soft_tissue;
  Role role = Role::traversed;
  double margin_mm = 0.0;     ///< [mm] given, else the class's [margins_mm] value (0 without a key)
  bool margin_given = false;  ///< margin_mm was in the table
  LabelSelector sel;
  int line = 0;               ///< the [[structure]] header's line in the table file (0: unknown)
  std::string key;            ///< "structure[i]" (1-based among every [[structure]] of the file)
};

/// [imaging]: the files, the transform rule and the field builder's settings.
struct ImagingSection {
  std::string folder;                   ///< the table file's folder ("" = the working directory)
  std::vector<std::string> labelmaps;   ///< resolved against folder; the first is the reference grid
  std::string sdf_file;                 ///< resolved; "" when not given
  std::string nifti_xform = "auto";     ///< auto | sform | qform
  double roi_margin_mm = 20.0;          ///< [mm] [0, 200]: targets and entry patch grown by this
  double clamp_mm = 40.0;               ///< [mm] [5, 63]: D_max (int16 holds ±64 mm)
  bool allow_coarse_grid = false;       ///< accept ‖h‖ > 4 mm
  std::vector<int> ignore;              ///< values deliberately unused, unique, in file order
  /// [imaging.fnv1a] pins: (key as written, resolved path, hash), in file order.
  struct Pin {
    std::string key, path;
    std::uint64_t hash = 0;
  };
  std::vector<Pin> fnv1a;
};

/// The [entry_patch] hint a scenario gives the ROI (§4.3): centre in LPS mm and radius.
struct EntryPatchHint {
  bool given = false;
  std::array<double, 3> center_lps_mm{0, 0, 0};
  double radius_mm = 0.0;
  std::string from_structure;
};

struct LabelTable {
  std::string file;  ///< the file it was read from
  ImagingSection imaging;
  std::vector<ImagedStructure> structures;  ///< imaged only, in file order
  std::array<double, kTissueClasses> margins_mm{};  ///< [mm] per class ([margins_mm] or defaults)
  EntryPatchHint entry_patch;  ///< from [entry_patch] center_mm / radius_mm when present
  bool from_scenario = false;  ///< the file is a scenario (it has [scenario])
};

/// The margins a standalone table gets for keys it does not give [mm]: the shipped phantom
/// scenario's bone 5, organ 3, vessel 3, tissue_surface 1; bowel = organ; collecting_system 2.
inline constexpr std::array<double, kTissueClasses> kDefaultMarginsMm{5, 3, 3, 1, 3, 2, 0, 0, 0, 0};

/// `class` of a [[structure]] table (tissue.hpp's names, "lung_pleura" too): refused with the
/// list of choices. The scenario loader's convex structures can use it as well.
TissueClass read_tissue_class(config::TomlTable& t);
/// `role`, default default_role(c): refused with the list of choices.
Role read_role(config::TomlTable& t, TissueClass c);

/// Whether a [[structure]] table is imaged: it has label, segment, segment_id or file.
bool is_imaged(const config::TomlTable& t);

/// [margins_mm] in mm. `required`: the four convex classes' keys must be there (a scenario);
/// otherwise missing keys take kDefaultMarginsMm (bowel still defaults to the organ value given).
std::array<double, kTissueClasses> read_margins_mm(config::TomlTable t, bool required);

/// [imaging] from its raw table (arrays are read here, so the raw node; `file` names it in
/// messages, `folder` resolves its paths). Checks: keys known, labelmaps unique non-empty
/// strings, nifti_xform one of three, ranges, ignore values 0…65535 unique, pins 16 hex digits.
ImagingSection read_imaging(const toml::table& imaging, const std::string& file, const std::string& folder);

/// One imaged [[structure]]: name, class, role, margin_mm, the selector; t.finish()es it.
/// `imaging` resolves mask files (its folder) and checks `labelmap` against its list.
ImagedStructure read_imaged_structure(config::TomlTable& t, const std::array<double, kTissueClasses>& margins_mm,
                                      const ImagingSection& imaging);

/// The label table of a parsed document whose root view is `root`: [imaging] (required when
/// there is an imaged structure, except with `labelmaps_given`) and every imaged [[structure]]
/// (convex ones skipped), then the checks across them: names unique (convex ones included),
/// ignore values not also mapped, every pin a file the table reads. Marks "imaging" and
/// "structure" read on root; does not finish root. margins_mm: the caller's [margins_mm].
LabelTable read_label_table(const config::TomlDocument& doc, config::TomlTable& root,
                            const std::array<double, kTissueClasses>& margins_mm);

/// A label table file (standalone, or a scenario read for its imaged structures).
LabelTable load_label_table(const std::string& path);
LabelTable parse_label_table(std::string_view text, const std::string& name);

/// Replaces (or sets) the labelmaps, as `pcnl-anatomy import LABELMAP` does: allowed when the
/// table lists at most one (structures bound to it follow); throws ConfigError otherwise.
void set_labelmap(LabelTable& table, const std::string& labelmap);

/// The files the importer reads, in hash order: labelmaps as listed, then mask files in structure
/// order (each once).
std::vector<std::string> input_files(const LabelTable& table);

/// Canonical text of what decides the fields: the labelmaps and mask files (relative to the
/// table's folder), nifti_xform, roi_margin_mm, clamp_mm, allow_coarse_grid, the ignore values
/// (sorted), and per structure (in order) name, class, role, effective margin, selector. Not in
/// it: key order, whitespace, comments, sdf_file (an output), the pins (they only check the
/// file hashes, which input_hash takes), line numbers, the unused [margins_mm] values.
std::string canonical_text(const LabelTable& table);

/// FNV-1a 64 of canonical_text, continued over each file hash (input_files order) as 16 hex
/// digits and ';' — the SDF header's input hash (§4.4).
std::uint64_t input_hash(const LabelTable& table, const std::vector<std::uint64_t>& file_hashes);

/// "9f0c2a1be83d4471": 16 lower-case hex digits.
std::string hex16(std::uint64_t h);

}  // namespace pcnl::anatomy
