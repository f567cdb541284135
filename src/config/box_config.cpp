#include "src/config/box_config.hpp"

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "src/config/toml_table.hpp"

namespace pcnl::config {

namespace {

constexpr double kMm = 1e-3;
constexpr double kDeg = 3.14159265358979323846 / 180.0;
// The Falcon's reach in its device frame: a box of about ±60 mm around (0, 0, 125) mm.
constexpr std::array<Range, 3> kHandleHomeMm{{{-60, 60, "mm"}, {-60, 60, "mm"}, {65, 185, "mm"}}};

std::string resolve(const std::string& file, const std::string& rel) {
  if (rel.empty()) return rel;
  const std::filesystem::path p(rel);
  if (p.is_absolute()) return rel;
  return (std::filesystem::path(file).parent_path() / p).lexically_normal().string();
}

double ranged_or(TomlTable& t, std::string_view key, double fallback, const Range& r, double scale = 1.0) {
  return t.number_in_or(key, fallback / scale, r) * scale;
}

int whole_or(TomlTable& t, std::string_view key, int fallback, const Range& r) {
  return static_cast<int>(t.integer_in_or(key, fallback, r));
}

/// A file named by `key` (already resolved) must be one this process can read: otherwise the
/// error names the key that names it, with its line, and the file.
void require_readable(const TomlTable& t, std::string_view key, const std::string& resolved) {
  if (resolved.empty()) return;
  const std::string why = unreadable_file(resolved);
  if (!why.empty()) t.fail(key, why + " ('" + printable_path(resolved) + "')");
}

void check_named_files(TomlTable& root, const BoxConfig& c) {
  TomlTable box = root.table("box");
  for (const auto& [key, file] : {std::pair<const char*, const std::string*>{"robot", &c.robot},
                                  {"safety", &c.safety},
                                  {"bending", &c.bending},
                                  {"scenario", &c.scenario},
                                  {"path", &c.path},
                                  {"field", &c.field}}) {
    require_readable(box, key, *file);
  }
  if (root.has("haptic")) require_readable(root.table("haptic"), "firmware", c.haptic.firmware);
}

template <class E>
E choice(TomlTable& t, std::string_view key, const char* fallback, std::initializer_list<std::pair<const char*, E>> options) {
  const std::string v = t.string_or(key, fallback);
  std::string list;
  for (const auto& [name, value] : options) {
    if (v == name) return value;
    list += list.empty() ? "" : " or ";
    list += std::string("\"") + name + "\"";
  }
  t.fail(key, "expected " + list + ", found \"" + v + "\"");
}

bool all_in_process(const BoxConfig& c) {
  return c.arm.backend == ArmBackend::sim && c.haptic.backend == HapticBackend::sim && c.node.backend == NodeBackend::sim;
}

// [box], [loop] and the three devices.
void read_devices(TomlTable& root, BoxConfig& c) {
  {
    TomlTable t = root.table("box");
    c.name = t.string_or("name", "control box");
    c.robot = resolve(c.file, t.string("robot"));
    c.limits = t.string_or("limits", "default");
    c.safety = resolve(c.file, t.string("safety"));
    c.bending = resolve(c.file, t.string("bending"));
    c.scenario = resolve(c.file, t.string_or("scenario", ""));
    c.path = resolve(c.file, t.string_or("path", ""));
    c.field = resolve(c.file, t.string_or("field", ""));
    t.finish();
  }
  if (root.has("loop")) {
    TomlTable t = root.table("loop");
    c.loop.period = ranged_or(t, "period_ms", c.loop.period, {0.25, 20, "ms"}, kMm);
    c.loop.virtual_time = t.boolean_or("virtual_time", false);
    c.loop.lock_memory = t.boolean_or("lock_memory", true);
    c.loop.priority = whole_or(t, "priority", 80, {0, 99, ""});
    c.loop.cpu = whole_or(t, "cpu", -1, {-1, 1023, ""});
    c.loop.tick_budget = ranged_or(t, "tick_budget_ms", 0.0, {0, 100, "ms"}, kMm);
    c.loop.stall_tolerance = ranged_or(t, "stall_tolerance_ms", 0.0, {0, 500, "ms"}, kMm);
    t.finish();
  }
  {
    TomlTable t = root.table("arm");
    c.arm.backend = choice<ArmBackend>(t, "backend", "sim", {{"sim", ArmBackend::sim}, {"tcp", ArmBackend::tcp}});
    c.arm.host = t.string_or("host", c.arm.host);
    c.arm.port = whole_or(t, "port", 10000, {1, 65535, ""});
    t.finish();
  }
  {
    TomlTable t = root.table("haptic");
    c.haptic.backend =
        choice<HapticBackend>(t, "backend", "sim", {{"sim", HapticBackend::sim}, {"falcon", HapticBackend::falcon}});
    c.haptic.firmware = resolve(c.file, t.string_or("firmware", ""));
    c.haptic.index = whole_or(t, "index", 0, {0, 15, ""});
    t.finish();
  }
  {
    TomlTable t = root.table("safety_node");
    c.node.backend = choice<NodeBackend>(t, "backend", "sim", {{"sim", NodeBackend::sim}, {"socketcan", NodeBackend::socketcan}});
    c.node.interface = t.string_or("interface", c.node.interface);
    c.node.node_id = whole_or(t, "node_id", 16, {1, 127, ""});
    c.node.host_id = whole_or(t, "host_id", 1, {1, 127, ""});
    if (c.node.node_id == c.node.host_id) t.fail("host_id", "expected an id different from node_id");
    t.finish();
  }
}

// [sim.phantom]: every key optional (the defaults are specs/registration.md §6's).
void read_phantom(TomlTable t, PhantomConfig& p) {
  p.seed = static_cast<std::uint64_t>(t.integer_in_or("seed", static_cast<std::int64_t>(p.seed), {0, 1e9, ""}));
  p.max_rotation = ranged_or(t, "max_deg", p.max_rotation, {0, 30, "deg"}, kDeg);
  p.max_translation = ranged_or(t, "max_mm", p.max_translation, {0, 50, "mm"}, kMm);
  p.tool_error = ranged_or(t, "tool_error_mm", p.tool_error, {0, 10, "mm"}, kMm);
  p.tool_axis_error = ranged_or(t, "tool_axis_error_deg", p.tool_axis_error, {0, 3, "deg"}, kDeg);
  p.touch_error_rms = ranged_or(t, "touch_error_rms_mm", p.touch_error_rms, {0, 5, "mm"}, kMm);
  p.repeatability = ranged_or(t, "repeatability_um", p.repeatability, {0, 100, "um"}, 1e-6);
  if (t.has("divot_mm")) {
    const auto d = t.numbers_in<3>("divot_mm", Range{-800, 800, "mm"});
    p.divot = kin::Vec3(d[0], d[1], d[2]) * kMm;
  }
  // The nominal placement: where the image's x and y axes point in the base frame (z = x × y),
  // and where its origin lies. Both axes or neither; they must be unit and orthogonal.
  if (t.has("image_x_in_base") || t.has("image_y_in_base")) {
    const auto x = t.numbers_in<3>("image_x_in_base", Range{-1, 1, ""});
    const auto y = t.numbers_in<3>("image_y_in_base", Range{-1, 1, ""});
    const kin::Vec3 ex(x[0], x[1], x[2]), ey(y[0], y[1], y[2]);
    if (std::abs(ex.norm() - 1) > 1e-6) t.fail("image_x_in_base", "expected a unit vector, found length " + config::format_number(ex.norm()));
    if (std::abs(ey.norm() - 1) > 1e-6) t.fail("image_y_in_base", "expected a unit vector, found length " + config::format_number(ey.norm()));
    if (std::abs(ex.dot(ey)) > 1e-6)
      t.fail("image_y_in_base", "expected a vector orthogonal to image_x_in_base, found a dot product of " + config::format_number(ex.dot(ey)));
    p.placement_rotation.col(0) = ex, p.placement_rotation.col(1) = ey, p.placement_rotation.col(2) = ex.cross(ey);
  }
  if (t.has("image_origin_mm")) {
    const auto o = t.numbers_in<3>("image_origin_mm", Range{-800, 800, "mm"});
    p.placement_translation = kin::Vec3(o[0], o[1], o[2]) * kMm;
  }
  t.finish();
}

// [teleop], [phases], the simulated [operator], [sim.phantom], [control] and [log]: all optional.
void read_motion(TomlTable& root, BoxConfig& c) {
  if (root.has("teleop")) {
    TomlTable t = root.table("teleop");
    TeleopConfig& m = c.teleop;
    m.scale = ranged_or(t, "scale", m.scale, {0.05, 5, ""});
    if (t.has("device_to_base")) {
      const auto rows = t.rows_in<3>("device_to_base", 3, 3, {-1, 1, ""});
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m.device_to_base(i, j) = rows[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      const double orth = (m.device_to_base * m.device_to_base.transpose() - kin::Mat3::Identity()).norm();
      if (orth > 1e-6 || m.device_to_base.determinant() < 0)
        t.fail("device_to_base", "expected a rotation matrix (orthonormal rows, determinant +1)");
    }
    m.clutch_button = whole_or(t, "clutch_button", 0, {0, 7, ""});
    if (t.has("handle_home_mm")) {
      const auto h = t.numbers_in<3>("handle_home_mm", kHandleHomeMm);
      m.handle_home = kin::Vec3(h[0], h[1], h[2]) * kMm;
    }
    m.align_stiffness = ranged_or(t, "align_stiffness_n_m", m.align_stiffness, {0, 2000, "N/m"});
    m.align_tolerance = ranged_or(t, "align_tolerance_mm", m.align_tolerance, {0.1, 50, "mm"}, kMm);
    m.align_speed = ranged_or(t, "align_speed_mm_s", m.align_speed, {0.1, 500, "mm/s"}, kMm);
    m.path_stiffness = ranged_or(t, "path_stiffness_n_m", m.path_stiffness, {0, 2000, "N/m"});
    t.finish();
  }
  if (root.has("phases")) {
    TomlTable t = root.table("phases");
    PhaseConfig& p = c.phases;
    p.standoff = ranged_or(t, "standoff_mm", p.standoff, {2, 100, "mm"}, kMm);
    p.approach_speed = ranged_or(t, "approach_speed_deg_s", p.approach_speed, {1, 40, "deg/s"}, kDeg);
    p.insert_speed = ranged_or(t, "insert_speed_mm_s", p.insert_speed, {0.5, 30, "mm/s"}, kMm);
    p.retract_speed = ranged_or(t, "retract_speed_mm_s", p.retract_speed, {0.5, 30, "mm/s"}, kMm);
    p.calyx_back_off = ranged_or(t, "calyx_back_off_mm", p.calyx_back_off, {0, 50, "mm"}, kMm);
    p.goal_radius = ranged_or(t, "goal_radius_mm", p.goal_radius, {0.2, 10, "mm"}, kMm);
    p.settle = ranged_or(t, "settle_mm", p.settle, {0.05, 5, "mm"}, kMm);
    p.compensate = t.boolean_or("compensate", true);
    p.tool = t.string_or("tool", p.tool);
    t.finish();
  }
  if (root.has("operator")) {
    TomlTable t = root.table("operator");
    c.op.skill = t.string_or("skill", c.op.skill);
    if (c.op.skill != "expert" && c.op.skill != "novice")
      t.fail("skill", "expected \"expert\" or \"novice\", found \"" + c.op.skill + "\"");
    c.op.seed = static_cast<unsigned>(t.integer_in_or("seed", 1, {0, 1e9, ""}));
    c.op.pace = ranged_or(t, "pace_mm_s", c.op.pace, {0.5, 50, "mm/s"}, kMm);
    t.finish();
  }
  if (root.has("sim")) {
    TomlTable sim = root.table("sim");
    if (sim.has("phantom")) read_phantom(sim.table("phantom"), c.phantom);
    sim.finish();
  }
  if (root.has("control")) {
    TomlTable t = root.table("control");
    c.socket = resolve(c.file, t.string_or("socket", c.socket));
    c.socket_group = t.string_or("group", "");
    c.socket_idle_timeout = ranged_or(t, "idle_timeout_s", c.socket_idle_timeout, {1, 86400, "s"});
    t.finish();
  }
  if (root.has("log")) {
    TomlTable t = root.table("log");
    c.log_dir = resolve(c.file, t.string_or("dir", c.log_dir));
    c.log_keep = ranged_or(t, "keep_mb", c.log_keep, {64, 1e7, "MB"}, 1e6);
    t.finish();
  }
}

BoxConfig read(const TomlDocument& doc, bool check_files) {
  BoxConfig c;
  c.file = doc.file();
  TomlTable root = TomlTable::root(doc);
  read_devices(root, c);
  read_motion(root, c);
  if (c.loop.virtual_time && !all_in_process(c)) {
    TomlTable t = root.table("loop");
    t.fail("virtual_time",
           "expected false: virtual time needs every device simulated in-process (arm, haptic and "
           "safety_node backends \"sim\")");
  }
  if (c.loop.stall_tolerance > 0 &&
      !(c.arm.backend == ArmBackend::sim || c.haptic.backend == HapticBackend::sim || c.node.backend == NodeBackend::sim)) {
    TomlTable t = root.table("loop");
    t.fail("stall_tolerance_ms", "expected 0 with every device real: the tolerance is for simulated boxes on shared hosts");
  }
  if (c.loop.tick_budget > 0 && !c.any_simulated()) {
    TomlTable t = root.table("loop");
    t.fail("tick_budget_ms", "expected 0 with every device real: the box keeps safety.toml's tick budget");
  }
  if (c.loop.virtual_time) c.loop.stall_tolerance = 0;
  root.finish();
  if (check_files) check_named_files(root, c);  // after every other check: the file's own errors first
  return c;
}

std::string override_arm(BoxConfig& c, const std::string& v) {
  const auto colon = v.rfind(':');
  if (colon == std::string::npos) return "--arm " + v + ": expected HOST:PORT";
  const double port = std::atof(v.c_str() + colon + 1);
  if (!(port >= 1 && port <= 65535)) return "--arm " + v + ": expected a port 1 to 65535";
  c.arm.backend = ArmBackend::tcp;
  c.arm.host = v.substr(0, colon);
  c.arm.port = static_cast<int>(port);
  return "";
}

}  // namespace

std::string override_box_config(BoxConfig& c, const std::string& flag, const std::string& v) {
  if ((flag == "path" || flag == "field") && !v.empty()) {
    const std::string why = unreadable_file(v);
    if (!why.empty()) return "--" + flag + " " + printable_path(v) + ": " + why;
  }
  if (flag == "path") c.path = v;
  else if (flag == "field") c.field = v;
  else if (flag == "socket") c.socket = v;
  else if (flag == "arm") return override_arm(c, v);
  else if (flag == "virtual-time") c.loop.virtual_time = true;
  else if (flag == "operator") {
    if (v != "expert" && v != "novice") return "--operator " + v + ": expected expert or novice";
    c.op.skill = v;
  } else if (flag == "seed") {
    char* end = nullptr;
    const double n = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || !(n >= 0 && n <= 1e9) || n != std::floor(n))
      return "--seed " + v + ": expected a whole number 0 to 1000000000";
    c.op.seed = static_cast<unsigned>(n);
  } else {
    return "--" + flag + ": not a config override";
  }
  return "";
}

std::string check_box_overrides(BoxConfig& c) {
  if (c.loop.virtual_time && !all_in_process(c))
    return "--virtual-time needs every device simulated in-process (the arm too: drop --arm)";
  if (c.loop.virtual_time) c.loop.stall_tolerance = 0;
  return "";
}

BoxConfig load_box_config(const std::string& path) { return read(TomlDocument::parse_file(path), true); }
BoxConfig parse_box_config(const std::string& text, const std::string& name) {
  return read(TomlDocument::parse_string(text, name), false);
}

}  // namespace pcnl::config
