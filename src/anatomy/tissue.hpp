// Tissue classes and roles of the label table (specs/imaging-anatomy.md §3), shared by the
// scenario (src/plan), the SDF file's field descriptors (u8 class, u8 role), the importer and the
// run-time guard. The first four classes are the convex scenarios' classes, in their order and
// with their names (a scenario's hash spells the class name, so existing path files keep their
// hashes); the class table's `lung_pleura` is accepted for `tissue_surface`.
//
//   class              default role   default margin key   distance field
//   bone               obstacle       bone                 yes
//   organ              obstacle       organ                yes
//   vessel             obstacle       vessel               yes
//   tissue_surface     obstacle       tissue_surface       yes   (lung, pleural recess; "lung_pleura")
//   bowel              obstacle       bowel (new key)      yes   (colon: retrorenal!)
//   collecting_system  obstacle       collecting_system    yes   (per label: calyces are targets)
//   stone              target         —                    yes
//   kidney             traversed      —                    yes
//   body               entry          —                    yes
//   soft_tissue        traversed      —                    no    (fat, muscle)
#pragma once

#include <cstdint>
#include <string_view>

namespace pcnl::anatomy {

enum class TissueClass : std::uint8_t {
  bone = 0,
  organ = 1,
  vessel = 2,
  tissue_surface = 3,
  bowel = 4,
  collecting_system = 5,
  stone = 6,
  kidney = 7,
  body = 8,
  soft_tissue = 9,
};
inline constexpr int kTissueClasses = 10;

/// What a structure does (§3): obstacle (clearance ≥ tool radius + margin), target (a path ends
/// inside), entry (its surface is the skin), traversed (allowed, shown), ignore.
enum class Role : std::uint8_t { obstacle = 0, target = 1, entry = 2, traversed = 3, ignore = 4 };
inline constexpr int kRoles = 5;

/// "bone", "organ", …, "tissue_surface", … (the spelling hashed and printed).
constexpr const char* name(TissueClass c) {
  constexpr const char* k[kTissueClasses] = {"bone",  "organ",  "vessel", "tissue_surface", "bowel", "collecting_system",
                                             "stone", "kidney", "body",   "soft_tissue"};
  return k[static_cast<int>(c)];
}
constexpr const char* name(Role r) {
  constexpr const char* k[kRoles] = {"obstacle", "target", "entry", "traversed", "ignore"};
  return k[static_cast<int>(r)];
}

/// The class named `s` ("lung_pleura" reads as tissue_surface); false if there is none.
constexpr bool parse_class(std::string_view s, TissueClass& out) {
  if (s == "lung_pleura") return out = TissueClass::tissue_surface, true;
  for (int c = 0; c < kTissueClasses; ++c) {
    if (s == name(static_cast<TissueClass>(c))) return out = static_cast<TissueClass>(c), true;
  }
  return false;
}
constexpr bool parse_role(std::string_view s, Role& out) {
  for (int r = 0; r < kRoles; ++r) {
    if (s == name(static_cast<Role>(r))) return out = static_cast<Role>(r), true;
  }
  return false;
}

/// The role a structure of class c has unless its table says `role = …`.
constexpr Role default_role(TissueClass c) {
  switch (c) {
    case TissueClass::stone: return Role::target;
    case TissueClass::kidney: return Role::traversed;
    case TissueClass::body: return Role::entry;
    case TissueClass::soft_tissue: return Role::traversed;
    default: return Role::obstacle;
  }
}

/// Whether the class gets a distance field (soft tissue does not).
constexpr bool has_field(TissueClass c) { return c != TissueClass::soft_tissue; }

/// Whether [margins_mm] holds a default margin for the class (the obstacle classes); the others
/// have none (0) unless a structure gives margin_mm.
constexpr bool has_margin_key(TissueClass c) { return static_cast<int>(c) <= static_cast<int>(TissueClass::collecting_system); }

}  // namespace pcnl::anatomy
