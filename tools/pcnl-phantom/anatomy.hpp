// The synthetic right-kidney patient of specs/imaging-anatomy.md §5: implicit shapes in LPS mm
// (patient prone; LPS is patient-based, so prone changes no coordinate), the label table, the
// analytic facts the tests check the voxels against, and the closed surfaces written as STL.
//
// Anatomy origin: the L1 vertebral body's centre. Labels are point samples of the shapes, one
// per point by the priority stone > calyx > pelvis > vessel > kidney (cortex, medulla, sinus fat)
// > bone > colon > liver > pleural recess > lung > muscle > fat > skin (body) > background.
// Seed 0 is the nominal anatomy of the spec's table; another seed jitters the parameters within
// plausible ranges (a fixed 64-bit generator: the same seed gives the same anatomy everywhere).
// The fat is then solved so that the distance from the lower posterior calyx's cup centre
// along its infundibulum axis (pelvis → cup, outward: papilla → skin) to the skin's outer
// surface is the asked skin-to-calyx distance, unless a fat thickness is given instead.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "src/anatomy/grid.hpp"
#include "src/anatomy/tissue.hpp"

namespace pcnl::phantom {

using anatomy::Mat3;
using anatomy::Vec3;

/// The box every variant's grid covers (spec §5): x ∈ [−170, 30], y ∈ [−80, 120], z ∈ [−120, 80] mm.
inline const Vec3 kBoxLo{-170, -80, -120};
inline const Vec3 kBoxHi{30, 120, 80};

/// One row of the label table (§5): value, Slicer segment name, scenario structure name, class,
/// the role when it differs from the class default, and the plot colour.
struct LabelInfo {
  std::uint8_t value;
  const char* segment;
  const char* name;
  anatomy::TissueClass tissue;
  const char* role;  ///< "" = the class default
  std::array<double, 3> color;
};

/// Every label of the table, in value order.
const std::vector<LabelInfo>& label_table();
/// The row of `value`, or nullptr.
const LabelInfo* find_label(std::uint8_t value);

/// Label values (§5 table).
enum Label : std::uint8_t {
  kBody = 1, kFat = 2, kMuscle = 3, kCortex = 4, kMedulla = 5, kSinus = 6, kPelvis = 7,
  kCalyxUpperPosterior = 8, kCalyxUpperAnterior = 9, kCalyxMiddlePosterior = 10, kCalyxMiddleAnterior = 11,
  kCalyxLowerPosterior = 12, kCalyxLowerAnterior = 13, kStone = 14,
  kRib11 = 20, kRib12 = 21, kVertebrae = 22, kLiver = 23, kColon = 24,
  kAorta = 25, kIvc = 26, kRenalArtery = 27, kRenalVein = 28, kLung = 29, kPleuralRecess = 30,
};

/// The parameters the spec's table calls parameters; nominal values by default.
struct Params {
  // body wall (muscle: a circular/elliptic cylinder along z)
  Vec3 body_center{0, -50, 0};
  double muscle_semi_x = 150, muscle_semi_y = 150, skin_mm = 2;
  // kidney
  Vec3 kidney_center{-65, 10, -20};
  Vec3 kidney_semi{55, 29, 17};           ///< along long axis, width (lateral), thickness (posterior)
  double coronal_deg = 15, sagittal_deg = 10, hilum_deg = 40;
  double cortex_mm = 6.5, medulla_depth_mm = 15.5;
  Vec3 sinus_center_local{0, -17, 0}, sinus_semi{30, 14, 9};
  Vec3 pelvis_center_local{0, -17, 0}, pelvis_semi{14, 9, 6};
  double ureter_radius = 2.5;
  // calyces
  double calyx_offset_mm = 38, cup_depth_mm = 16, infundibulum_radius = 3.5, cup_radius = 5;
  double branch_offset_mm = 0;           ///< where the upper/lower infundibula leave the pelvis
  double posterior_row_deg = 20, anterior_row_deg = 60;
  // stones
  double stone_lower_diameter = 12, stone_pelvis_diameter = 8;
  std::array<double, 3> branched_diameters{8, 6, 7};  ///< A (in the lower anterior cup), B, C
  double branched_arm_mm = 10, branched_angle_deg = 100, branched_rod_radius = 1.5;
  // ribs: quadratic Béziers (joint, control, end), elliptic section semi-axes
  std::array<Vec3, 3> rib11{Vec3(-20, 25, 70), Vec3(-95, 78, 56), Vec3(-136, -4, 30)};
  std::array<Vec3, 3> rib12{Vec3(-20, 25, 35), Vec3(-70, 62, 22), Vec3(-108, 36, 5)};
  double rib_semi_major = 6, rib_semi_minor = 4;
  // vertebrae T11 … L3
  double vertebra_semi_x = 22, vertebra_semi_y = 16, vertebra_height = 26, disc_height = 9;
  double spinous_to_y = 75, transverse_to_x = 45;
  // liver
  Vec3 liver_center{-80, -40, 75}, liver_semi{75, 70, 60};
  double liver_kidney_gap = 5;
  // colon
  double colon_radius = 22;
  Vec3 colon_shift{0, 0, 0};
  // vessels
  Vec3 aorta_xy{18, -28, 0};
  double aorta_radius = 11;
  Vec3 ivc_xy{-22, -26, 0};
  double ivc_radius = 12, artery_radius = 2.8, vein_radius = 5;
  double artery_z = -17.5;                ///< in the L1/L2 disc space, behind the IVC
  // lung and pleura
  double thorax_wall_mm = 12, lung_medial_x = -28;
  double dome_top_z = 70, dome_center_x = -75, dome_center_y = -30, dome_curvature_mm = 180;
  double lung_floor_z = 20;               ///< the lung's base never below (posteriorly: T12/L1)
  double recess_mm = 5, rib12_level_z = 5;
  // skin-to-calyx
  double target_skin_calyx_mm = 95;
  std::optional<double> fat_mm;           ///< given: not solved
  bool retrorenal = false;
};

/// The parameters jittered by `seed` (0: unchanged); `draw` picks another jitter of the same seed.
Params jittered(Params p, std::uint64_t seed, int draw = 0);

/// A fat thickness the spec's range (5–60 mm) cannot give the asked skin-to-calyx distance.
class FatRangeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A polyline tube (round or elliptic section).
struct Tube {
  std::vector<Vec3> points;
  double semi_a = 0, semi_b = 0;          ///< round: equal
  bool closed_ends = true;                ///< flat caps at the ends (no point beyond them)
  Vec3 lo, hi;                            ///< bounding box of the tube
  bool contains(const Vec3& p) const;
};

struct Calyx {
  std::uint8_t label;
  Vec3 start;     ///< where the infundibulum leaves the pelvis
  Vec3 capsule;   ///< the capsule point the calyx faces
  Vec3 cup;       ///< cup centre, cup_depth under the capsule along start → capsule
  Vec3 axis;      ///< unit, start → cup (papilla → skin when continued)
  double cup_radius;
};

struct Sphere {
  Vec3 c;
  double r;
};

class Anatomy {
 public:
  explicit Anatomy(const Params& p);

  /// The label at an LPS point [mm] and the label the point would have without the stones.
  std::uint8_t label(const Vec3& p, std::uint8_t* without_stone = nullptr) const;

  const Params& params() const { return p_; }
  /// The largest fat that keeps the skin of the back (+y) and the right flank (−x) a millimetre
  /// inside the box.
  double box_fat_limit() const;
  double fat_mm() const { return fat_; }
  /// Skin-to-calyx distance along the lower posterior calyx's axis for this fat [mm].
  double skin_calyx_mm() const { return skin_calyx_; }
  /// Where that ray leaves the skin (LPS).
  Vec3 skin_exit() const { return skin_exit_; }
  /// The outward unit normal of the skin surface at an LPS point on (or near) it.
  Vec3 skin_normal(const Vec3& p) const;
  /// The point of the skin's outer surface in the direction of (x, y) from the body axis, at z.
  Vec3 skin_point(double x_hint, double y_hint, double z) const;
  /// The back's skin point at x (posterior side) and z.
  Vec3 back_skin_point(double x, double z) const;

  // The primitives (LPS mm), for truth.json and the tests.
  Mat3 kidney_frame() const { return k_; }  ///< columns: long axis (to the upper pole), lateral, posterior
  Vec3 kidney_pole(bool upper) const;
  const std::vector<Calyx>& calyces() const { return calyces_; }
  const Calyx& lower_posterior() const { return calyces_[4]; }
  Vec3 pelvis_center() const;
  const Sphere& stone_lower() const { return stone_lower_; }
  const Sphere& stone_pelvis() const { return stone_pelvis_; }
  const std::array<Sphere, 3>& branched() const { return branched_; }
  const Tube& rib(int n) const { return n == 11 ? rib11_ : rib12_; }
  const Tube& colon() const { return colon_; }
  const Tube& ureter() const { return ureter_; }
  const Tube& artery() const { return artery_; }
  const Tube& vein() const { return vein_; }
  const std::vector<double>& vertebra_z() const { return vert_z_; }
  double muscle_radius_y() const { return p_.muscle_semi_y; }

  /// Unsigned distance from an LPS point to the kidney's capsule; negative inside (depth).
  double kidney_signed_distance(const Vec3& p) const;

 private:
  std::uint8_t body_label(const Vec3& p) const;
  bool in_liver(const Vec3& p) const;
  bool in_vertebra(const Vec3& p) const;
  std::uint8_t kidney_label(const Vec3& p) const;  ///< 0 outside the kidney's own labels
  double lung_dome(double x, double y) const;

  Params p_;
  double fat_ = 0, skin_calyx_ = 0;
  Vec3 skin_exit_;
  Mat3 k_;  // kidney frame
  std::vector<Calyx> calyces_;
  Sphere stone_lower_, stone_pelvis_;
  std::array<Sphere, 3> branched_;
  Tube branched_rods_;  // two rods B–A and B–C
  Tube rib11_, rib12_, colon_, ureter_, artery_, vein_;
  std::vector<double> vert_z_;
};

/// Ray from `o` along unit `u` in the xy-plane against the ellipse |(q − c) / semi| = 1
/// (o inside): the distance to the exit.
double ray_exit_ellipse(const Vec3& o, const Vec3& u, const Vec3& c, double sx, double sy);

/// Unsigned distance from local point y to the ellipsoid with semi-axes e (exact, by bisection).
double ellipsoid_distance(const Vec3& y, const Vec3& e);

/// Closed triangle meshes of the analytic surfaces (LPS mm, outward): vertices, triangles.
struct TriMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::int32_t, 3>> triangles;
};
TriMesh kidney_mesh(const Anatomy& a, int rings = 48, int segments = 96);
TriMesh tube_mesh(const Tube& t, int segments = 32);

/// The anatomy of `seed` over `base` (retrorenal, fat or skin-to-calyx as set there): jittered,
/// and for a seed ≠ 0 drawn again (up to 16 times, deterministically) while the solved fat falls
/// outside 5–60 mm or puts the skin of the back or the right flank outside the box (the first
/// draw within 5–60 mm if none fits the box); `draw` says which draw it is. Throws
/// FatRangeError when no draw is within 5–60 mm.
Anatomy make_anatomy(const Params& base, std::uint64_t seed, int* draw = nullptr);

}  // namespace pcnl::phantom
