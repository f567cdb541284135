// A planning scenario (specs/path-planning.md): the anatomy as named convex structures with a
// tissue class, the skin patch, the entry points and the targets, in the robot base frame, and
// the tool and planner settings. Read from TOML, validated with errors naming file, key and line;
// a scenario that loads is self-consistent (entries on the skin, targets inside the body and
// clear of every obstacle). Whether the Meca500 reaches it is a separate check (reach.hpp) since
// it needs the robot's config. Every number has a physical range (docs/config-ranges.md), refused
// outside it as "file:line:col: key: expected a value in [a, b] unit, found v"; structure shapes
// have the shared region reader's (src/safety/region_config.hpp).
//
// The hash covers what a path depends on (anatomy, skin, entries, targets, tool), not comments,
// description or planner settings: a path file carries it, and is refused against any scenario
// whose hash differs.
//
// Frame and fiducials (specs/registration.md §1, §3.1): `[frame] name = "base" | "image"` says
// where the scenario's coordinates live (missing: "base", the robot's frame, as every scenario
// before registration); an "image" scenario declares `convention = "LPS" | "RAS"` (no default)
// and a RAS file is turned into LPS at load (every position and direction: p_LPS = F·p_RAS,
// F = diag(−1, −1, 1)), so that inside the program an image scenario is always LPS.
// `[[fiducial]]` lists the registration's divots: name, position_mm, role "fit" | "check" and
// `approach`, the direction the tip comes from (pointing away from the divot, out of the
// surface; the shaft's insertion direction is −approach). Any fiducial given: ≥ 4 fit and ≥ 1
// check, names unique. The hash covers frame, convention and fiducials only when the scenario
// has an image frame or fiducials, so that the hash of a scenario without them (and every path
// file planned on it) stays what it was.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <memory>

#include "src/anatomy/tissue.hpp"
#include "src/kinematics/types.hpp"
#include "src/safety/forbidden_region.hpp"

namespace pcnl::anatomy {
struct Sdf;  // src/anatomy/sdf.hpp: the imaged anatomy's distance fields
}

namespace pcnl::reg {
enum class Convention;  // src/reg/transform.hpp: lps (0), ras; kept out of this header's includes (toml++)
}

namespace pcnl::plan {

using Vec3 = kin::Vec3;

/// The label table's classes (src/anatomy/tissue.hpp); the first four are the convex
/// scenarios' bone, organ, vessel, tissue_surface.
using TissueClass = anatomy::TissueClass;
using anatomy::kTissueClasses;
using anatomy::name;

/// [m] Every position of a scenario (and of a path planned in it) lies within ±kBodyBox of the
/// robot base on each axis: a patient on the table beside a Meca500 (reach 0.33 m), with room to
/// spare; a value outside is a typo or a unit mistake (metres written as millimetres).
inline constexpr double kBodyBox = 1.0;

struct Structure {
  std::string name;
  TissueClass tissue = TissueClass::organ;
  bool obstacle = true;         ///< false: shown, never avoided (the kidney the path enters)
  safety::ConvexRegion region;  ///< scenario frame [m]; unused for an imaged structure
  double margin = 0.0;          ///< [m] required clearance beyond the tool's radius
  /// An imaged structure (specs/imaging-anatomy.md §3: label, segment or mask file) has no
  /// convex region: its voxels are in the distance fields of Scenario::sdf, and `field` is the
  /// index of the field that holds it (its class's, or its own for a target or the entry
  /// surface), −1 when it has none (soft tissue). Obstacles are guarded through ψ, the folded
  /// safety field (Scenario::safety_field), which already holds the margin.
  bool imaged = false;
  anatomy::Role role = anatomy::Role::obstacle;  ///< imaged: its role; convex: obstacle or traversed
  int field = -1;
};

struct Entry {
  std::string name;
  Vec3 position = Vec3::Zero();  ///< [m] on the skin patch
};

struct Target {
  std::string name;
  std::string kind;                   ///< "stone" or "calyx"
  Vec3 position = Vec3::Zero();       ///< [m]
  bool has_approach = false;          ///< a calyx's axis constrains the arrival direction
  Vec3 approach_axis = Vec3::Zero();  ///< unit, the direction of travel into the calyx
  double max_approach_angle = 0.0;    ///< [rad]
};

/// The skin around the entries as a planar patch; the planner may choose the entry inside it.
struct SkinPatch {
  Vec3 center = Vec3::Zero();         ///< [m]
  Vec3 normal = Vec3::UnitZ();        ///< unit, outward (away from the body)
  Vec3 u_axis = Vec3::UnitX();        ///< unit, in the plane
  Vec3 v_axis = Vec3::UnitY();        ///< normal × u_axis
  double half_u = 0.0, half_v = 0.0;  ///< [m] extent along u_axis and v_axis
  double stiffness = 0.0;             ///< [N/m] k_s of the entry stretch energy ½·k_s·δ²
  double max_stretch = 0.0;           ///< [m] constraint on δ
  double max_entry_angle = 0.0;       ///< [rad] between the path's first direction and −normal
};

/// A registration divot (specs/registration.md §3.1), in the scenario's frame.
struct Fiducial {
  enum class Role : std::uint8_t { fit, check };
  std::string name;
  Vec3 position = Vec3::Zero();   ///< [m] scenario frame: image (LPS) or base
  Role role = Role::fit;          ///< fit: used in the rigid fit; check: the verification touch
  Vec3 approach = Vec3::UnitZ();  ///< unit, scenario frame: the direction the tip comes from (out of the surface)
};
const char* name(Fiducial::Role r);  ///< "fit", "check"

/// What frame a scenario's coordinates are in.
enum class Frame : std::uint8_t { base, image };
const char* name(Frame f);  ///< "base", "image"

struct ToolSpec {
  std::string name;
  double radius = 0.0;         ///< [m]
  double max_curvature = 0.0;  ///< [1/m] the path's κ limit for this tool
};

struct PlannerSettings {
  int control_points = 3;         ///< free interior control points, 3..5
  double corridor_radius = 0.03;  ///< [m] lateral bound of those points around EG
  int samples = 100;              ///< along u (multiple of 4: Gauss–Legendre groups)
  double influence = 0.015;       ///< [m] clearance beyond which the proximity cost is zero
  int population = 200;
  int generations = 250;
  std::uint64_t seed = 1;
};

struct Scenario {
  std::string file;
  std::string name, description;
  ToolSpec tool;
  SkinPatch skin;
  std::vector<Entry> entries;
  std::vector<Target> targets;
  std::vector<Structure> structures;
  std::array<double, kTissueClasses> margins{};  ///< [m] per class
  PlannerSettings planner;
  Frame frame = Frame::base;                          ///< [frame] name (missing: base)
  reg::Convention convention{};                       ///< LPS (0) or as declared (image frame); the data are LPS after loading
  std::vector<Fiducial> fiducials;                    ///< file order
  /// Imaged anatomy ([imaging], specs/imaging-anatomy.md): the SDF file's fields in the image
  /// frame (LPS mm; query them in metres with SdfLookup(sdf, field, I, 0)), shared by copies of
  /// the scenario (a registered copy too: the lookup takes the transform); null without imaging.
  /// Every clearance is the minimum over the convex structures and ψ.
  std::shared_ptr<const anatomy::Sdf> sdf;
  std::string sdf_file;   ///< as loaded (absolute or relative to the working directory)
  int safety_field = -1;  ///< ψ's index in sdf->fields (role safety), −1 without imaging
  std::uint64_t sdf_hash = 0;        ///< FNV-1a 64 of the SDF file's bytes (in the scenario hash)
  std::uint64_t sdf_input_hash = 0;  ///< its header's hash of the label table and the pinned input files
  /// What loading found worth saying but not refusing (a branched stone's centroid outside it,
  /// a curved entry patch, a missing bowel label, …), for the tools and the box to print.
  std::vector<std::string> notes;
  std::uint64_t hash = 0;

  int entry_index(const std::string& name) const;     ///< -1 if absent
  int target_index(const std::string& name) const;    ///< -1 if absent
  int fiducial_index(const std::string& name) const;  ///< -1 if absent
  int fit_count() const;                              ///< fiducials with role fit
};

/// Throws config::ConfigError (file:line:col: key: message) for anything malformed or
/// inconsistent; nothing is returned then.
Scenario load_scenario(const std::string& path);
Scenario parse_scenario(const std::string& text, const std::string& name);

/// FNV-1a over the canonical text of what a path depends on.
std::uint64_t scenario_hash(const Scenario& s);
std::string hash_hex(std::uint64_t h);  ///< 16 hex digits

}  // namespace pcnl::plan
