// `make install` as a packager runs it: `make install DESTDIR=<tmp> PREFIX=/usr` from the
// repository puts exactly the expected files there with their modes; pcnl.pc and pcnld.service
// name /usr and /etc, never the staging directory; a consumer program builds against the staged
// headers and library with the flags of pcnl.pc and runs; an installed tool finds its helper
// script outside the repository; uninstall leaves no file; an edited config survives reinstall
// and uninstall; a relative PREFIX is refused before anything is written. The installed tree
// runs from / (nothing of the repository in reach): the unit declares the directories user
// pcnl writes, the installed configs point at the installed paths, the tools find their configs
// by the one search order ($PCNL_CONFIG_DIR here) and say which file they used, a config found
// nowhere names every place looked in, and each --help states the order.
//
// The test installs the build `make test` has just made (PCNL_CONF, and BUILD from
// PCNL_BIN_DIR) and checks first, with `make -q`, that installing will compile nothing.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "test/support/kin_fixtures.hpp"
#include "test/support/process.hpp"

namespace {

namespace fs = std::filesystem;

using Result = pcnl::testing::ToolRun;

Result sh(const std::string& cmd) { return pcnl::testing::run_shell(cmd + " </dev/null"); }

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// What runs an installed program: nothing natively; under qemu-user the emulator
/// (tools/cross/test.sh sets PCNL_EMULATOR and QEMU_LD_PREFIX; no binfmt_misc is registered).
std::string emulator() {
  const char* e = std::getenv("PCNL_EMULATOR");
  return e ? std::string(e) + " " : std::string();
}

std::string text(const fs::path& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

unsigned mode_of(const fs::path& f) {
  struct stat st {};
  return stat(f.c_str(), &st) == 0 ? st.st_mode & 07777u : 0u;
}

const fs::path& root() {
  static const fs::path r = fs::absolute(pcnl::testing::repo_path(".")).lexically_normal();
  return r;
}

/// BUILD of the build under test (PCNL_BIN_DIR's parent), relative to the repository if inside.
std::string build_dir() {
  fs::path build = fs::absolute(pcnl::testing::bin_dir()).lexically_normal();
  if (build.filename().empty()) build = build.parent_path();
  build = build.parent_path();
  const fs::path rel = build.lexically_relative(root());
  const bool inside = !rel.empty() && *rel.begin() != "..";
  return (inside ? rel : build).string();
}

/// CONF and BUILD of the build under test, as `make test` ran it.
std::string build_vars() {
  const char* c = std::getenv("PCNL_CONF");
  return std::string("CONF=") + (c ? c : "release") + " BUILD=" + build_dir();
}

/// make in the repository, without the MAKEFLAGS of the `make test` that runs this test.
Result make(const std::string& args) {
  return sh("env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make --no-print-directory -C '" + root().string() + "' " + build_vars() +
            " " + args);
}

/// Every regular file under `dir`, relative to it.
std::set<std::string> files_under(const fs::path& dir) {
  std::set<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_directory()) out.insert(fs::relative(e.path(), dir).string());
  }
  return out;
}

/// What install must put under DESTDIR for PREFIX=/usr, with each file's mode, from the tree.
std::map<std::string, unsigned> expected_files() {
  std::map<std::string, unsigned> want = {
      {"usr/lib/libpcnl.a", 0644},
      {"usr/lib/pkgconfig/pcnl.pc", 0644},
      {"usr/lib/systemd/system/pcnld.service", 0644},
      {"usr/lib/sysusers.d/pcnl.conf", 0644},
  };
  for (const char* top : {"src", "hal", "fsm"}) {
    for (const auto& e : fs::recursive_directory_iterator(root() / top)) {
      if (e.path().extension() == ".hpp") want["usr/include/pcnl/" + fs::relative(e.path(), root()).string()] = 0644;
    }
  }
  for (const auto& t : fs::directory_iterator(root() / "tools")) {
    if (!fs::exists(t.path() / "main.cpp")) continue;
    const std::string name = t.path().filename().string();
    want["usr/bin/" + name] = 0755;
    for (const auto& f : fs::directory_iterator(t.path())) {
      const std::string ext = f.path().extension().string();
      if (ext != ".cpp" && ext != ".hpp" && ext != ".png") {
        want["usr/share/pcnl/" + name + "/" + f.path().filename().string()] = 0644;
      }
    }
  }
  for (const char* dir : {"config", "config/scenarios"}) {
    for (const auto& f : fs::directory_iterator(root() / dir)) {
      if (f.path().extension() == ".toml") want["etc/pcnl/" + fs::relative(f.path(), root() / "config").string()] = 0644;
    }
  }
  for (const auto& f : fs::directory_iterator(root() / "config/udev")) {
    want["usr/lib/udev/rules.d/" + f.path().filename().string()] = 0644;
  }
  return want;
}

bool tools_present() { return sh("command -v make && command -v g++").status == 0; }

class MakeInstall : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    present_ = tools_present();
    if (!present_) return;
    // One directory per process: worktrees on one host run this suite at the same time.
    tmp_ = fs::path(::testing::TempDir()) / ("pcnl-install-" + std::to_string(getpid()));
    fs::remove_all(tmp_);
    fs::create_directories(tmp_ / "work");
    uptodate_ = make("-q tools " + build_dir() + "/libpcnl.a");
    if (uptodate_.status == 0) install_ = install(dest());
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    if (!tmp_.empty()) fs::remove_all(tmp_, ec);
  }
  void SetUp() override {
    if (!present_) GTEST_SKIP() << "make or g++ is not installed: make install not checked";
    ASSERT_EQ(uptodate_.status, 0) << "the library and tools of " << build_vars()
                                   << " are not built or not up to date; this test installs them and must not "
                                      "build them (run `make test`, or `make tools` with the same CONF)\n"
                                   << uptodate_.out;
    ASSERT_EQ(install_.status, 0) << install_.out;
  }
  static Result install(const fs::path& destdir) { return make("install PREFIX=/usr DESTDIR='" + destdir.string() + "'"); }
  static fs::path dest() { return tmp_ / "dest"; }
  /// The installed `tool` run from / with `env` (env(1) arguments) before it.
  static Result from_root(const std::string& env, const std::string& tool, const std::string& args) {
    return sh("cd / && env " + env + " " + emulator() + "'" + (dest() / "usr/bin" / tool).string() + "' " + args);
  }
  static std::string config_dir_env() { return "PCNL_CONFIG_DIR='" + (dest() / "etc/pcnl").string() + "'"; }
  static fs::path work() { return tmp_ / "work"; }

  static bool present_;
  static fs::path tmp_;
  static Result uptodate_, install_;
};
bool MakeInstall::present_ = false;
fs::path MakeInstall::tmp_;
Result MakeInstall::uptodate_, MakeInstall::install_;

TEST_F(MakeInstall, PutsExactlyTheExpectedFilesWithTheirModes) {
  const std::map<std::string, unsigned> want = expected_files();
  const std::set<std::string> got = files_under(dest());
  for (const auto& [file, mode] : want) {
    if (!got.count(file)) {
      ADD_FAILURE() << file << " not installed";
    } else {
      EXPECT_EQ(mode_of(dest() / file), mode) << file;
    }
  }
  for (const std::string& file : got) EXPECT_TRUE(want.count(file)) << file << " installed but not expected";
  EXPECT_TRUE(want.count("usr/share/pcnl/pcnl-plan/plot_plan.py")) << "the tree has changed under this test";
  EXPECT_TRUE(want.count("usr/include/pcnl/src/kinematics/chain.hpp"));
  EXPECT_TRUE(want.count("etc/pcnl/scenarios/phantom.toml"));
}

TEST_F(MakeInstall, PkgConfigFileNamesThePrefixAndTheMakefilesVersion) {
  const std::string pc = text(dest() / "usr/lib/pkgconfig/pcnl.pc");
  const std::string makefile = text(root() / "Makefile");
  const auto at = makefile.find("\nPCNL_VERSION := ");
  ASSERT_NE(at, std::string::npos) << "PCNL_VERSION is defined once, in the Makefile";
  const std::string version = makefile.substr(at + 17, makefile.find('\n', at + 1) - at - 17);
  EXPECT_EQ(version, "0.9.0");
  EXPECT_TRUE(has(pc, "\nprefix=/usr\n")) << pc;
  EXPECT_TRUE(has(pc, "\nlibdir=${prefix}/lib\n")) << pc;
  EXPECT_TRUE(has(pc, "\nincludedir=${prefix}/include\n")) << pc;
  EXPECT_TRUE(has(pc, "\nVersion: " + version + "\n")) << pc;
  EXPECT_TRUE(has(pc, "\nCflags: -I${includedir}/pcnl")) << pc;
  EXPECT_TRUE(has(pc, "\nLibs: -L${libdir} -lpcnl -pthread")) << pc;
  EXPECT_TRUE(has(pc, "\nRequires: eigen3 tomlplusplus ccd libftdi1\n")) << pc;
  EXPECT_FALSE(has(pc, "@")) << "a placeholder left: " << pc;
  EXPECT_FALSE(has(pc, dest().string())) << "DESTDIR leaked into pcnl.pc";
}

TEST_F(MakeInstall, UnitStartsTheInstalledDaemonWithTheInstalledConfig) {
  const std::string unit = text(dest() / "usr/lib/systemd/system/pcnld.service");
  EXPECT_TRUE(has(unit, "\nExecStart=/usr/bin/pcnld --config /etc/pcnl/box.toml\n")) << unit;
  for (const char* line : {"Type=simple", "User=pcnl", "Group=pcnl", "RuntimeDirectory=pcnl", "Restart=no", "KillSignal=SIGTERM",
                           "TimeoutStopSec=5", "LimitRTPRIO=99", "LimitMEMLOCK=infinity",
                           "AmbientCapabilities=CAP_SYS_NICE CAP_IPC_LOCK", "SupplementaryGroups=plugdev"}) {
    EXPECT_TRUE(has(unit, std::string("\n") + line + "\n")) << line;
  }
  EXPECT_TRUE(has(text(root() / "config/udev/99-novint-falcon.rules"), "GROUP=\"plugdev\""))
      << "the unit's supplementary group is the udev rule's";
  EXPECT_TRUE(has(text(dest() / "usr/lib/sysusers.d/pcnl.conf"), "\nu pcnl "));
  EXPECT_FALSE(has(unit, "@")) << "a placeholder left";
  EXPECT_FALSE(has(unit, dest().string())) << "DESTDIR leaked into the unit";
}

// GIVEN the installed unit WHEN read THEN systemd makes /run/pcnl, /var/log/pcnl and /var/lib/pcnl for user pcnl.
TEST_F(MakeInstall, UnitDeclaresTheRuntimeLogsAndStateDirectories) {
  const std::string unit = text(dest() / "usr/lib/systemd/system/pcnld.service");
  for (const char* line : {"RuntimeDirectory=pcnl", "LogsDirectory=pcnl", "StateDirectory=pcnl"}) {
    EXPECT_TRUE(has(unit, std::string("\n") + line + "\n")) << line << "\n" << unit;
  }
}

// GIVEN the installed box.toml and sim.toml WHEN read THEN the socket is under /run/pcnl and the logs under
// /var/log/pcnl (the unit's directories), while the repository's sim.toml keeps its ../out for make run.
TEST_F(MakeInstall, InstalledConfigsPointAtTheInstalledPaths) {
  for (const char* f : {"box.toml", "sim.toml"}) {
    const std::string c = text(dest() / "etc/pcnl" / f);
    EXPECT_TRUE(has(c, "\nsocket = \"/run/pcnl/pcnld.sock\"")) << f;
    EXPECT_TRUE(has(c, "\ndir = \"/var/log/pcnl\"")) << f;
    EXPECT_FALSE(has(c, "../out")) << f;
    EXPECT_TRUE(has(c, "robot    = \"meca500.toml\"")) << f << ": resolved beside the installed file";
  }
  EXPECT_TRUE(has(text(root() / "config/sim.toml"), "\nsocket = \"../out/pcnld.sock\""));
}

// GIVEN the installed tree WHEN pcnl-ik runs from / with PCNL_CONFIG_DIR at the installed configs THEN it
// finds meca500.toml there, says so on stderr, and its JSON on stdout stays clean.
TEST_F(MakeInstall, AnInstalledToolFromTheRootFindsItsConfigThroughPcnlConfigDir) {
  const std::string used = "pcnl-ik: config " + (dest() / "etc/pcnl/meca500.toml").string() + " (from $PCNL_CONFIG_DIR)\n";
  const Result r = from_root(config_dir_env(), "pcnl-ik", "fk --joints 0,0,0,0,0,0");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, used)) << r.out;
  EXPECT_TRUE(has(r.out, "flange [mm]        190 0 308")) << r.out;
  const Result json = from_root(config_dir_env(), "pcnl-ik", "fk --joints 0,0,0,0,0,0 --json 2>/dev/null");
  ASSERT_EQ(json.status, 0) << json.out;
  EXPECT_EQ(json.out.rfind("{\"status\":\"ok\"", 0), 0u) << json.out;
  EXPECT_EQ(json.out.find('\n'), json.out.size() - 1) << "one JSON line only: " << json.out;
  const Result bend = from_root(config_dir_env(), "pcnl-bend", "forward");
  ASSERT_EQ(bend.status, 0) << bend.out;
  EXPECT_TRUE(has(bend.out, "pcnl-bend: config " + (dest() / "etc/pcnl/bending.toml").string() + " (from $PCNL_CONFIG_DIR)"))
      << bend.out;
}

// GIVEN the installed sim.toml WHEN the installed pcnld runs it from / THEN every file it names resolves
// beside it (robot, safety, bending, scenario) and the simulated box runs.
TEST_F(MakeInstall, TheInstalledDaemonRunsTheInstalledSimulatedBoxFromTheRoot) {
  const std::string etc = (dest() / "etc/pcnl").string();
  const Result r = from_root(
      config_dir_env(), "pcnld",
      "--config '" + etc + "/sim.toml' --virtual-time --socket '' --log '" + (work() / "sim.log").string() + "' --duration 0.2");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: config " + etc + "/sim.toml (from --config)")) << r.out;
  EXPECT_TRUE(has(r.out, "structures of " + etc + "/scenarios/phantom.toml")) << r.out;
  EXPECT_TRUE(has(r.out, "safety node up")) << r.out;
}

// GIVEN no config anywhere in reach WHEN an installed tool runs from / THEN it fails naming every place it
// looked in, in the search order.
TEST_F(MakeInstall, AConfigFoundNowhereNamesEveryPlaceLookedIn) {
  if (fs::exists("/etc/pcnl/meca500.toml")) GTEST_SKIP() << "/etc/pcnl/meca500.toml is installed on this host";
  const fs::path empty = work() / "empty-config";
  fs::create_directories(empty);
  const Result r = from_root("PCNL_CONFIG_DIR='" + empty.string() + "'", "pcnl-ik", "fk --joints 0,0,0,0,0,0");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "meca500.toml: no such config file; looked in " + (empty / "meca500.toml").string() +
                             ", /etc/pcnl/meca500.toml, config/meca500.toml (from the working directory /)"))
      << r.out;
  const Result unset = from_root("-u PCNL_CONFIG_DIR", "pcnl-ik", "fk --joints 0,0,0,0,0,0");
  EXPECT_EQ(unset.status, 2) << unset.out;
  EXPECT_TRUE(has(unset.out, "looked in /etc/pcnl/meca500.toml, config/meca500.toml (from the working directory /)"))
      << unset.out;
  EXPECT_TRUE(has(unset.out, "($PCNL_CONFIG_DIR is not set)")) << unset.out;
}

// GIVEN each installed tool that reads config files WHEN asked for --help THEN it states the search order.
TEST_F(MakeInstall, EveryConfigReadingToolStatesTheSearchOrderInItsHelp) {
  for (const char* tool : {"pcnld", "pcnl-ik", "pcnl-field", "pcnl-plan", "pcnl-bend", "pcnl-assess", "pcnl-register"}) {
    const Result r = from_root("-u PCNL_CONFIG_DIR", tool, "--help");
    EXPECT_EQ(r.status, 0) << tool << ": " << r.out;
    EXPECT_TRUE(has(r.out, "looks for the file by name in $PCNL_CONFIG_DIR, then /etc/pcnl")) << tool << ": " << r.out;
    EXPECT_TRUE(has(r.out, "config/ under the working directory")) << tool;
  }
}

TEST_F(MakeInstall, AConsumerBuildsWithThePkgConfigFlagsAndRuns) {
  if (std::getenv("PCNL_EMULATOR")) GTEST_SKIP() << "under " << std::getenv("PCNL_EMULATOR") << ": the consumer is the host's";
  std::ofstream(work() / "consumer.cpp") << R"(#include <cmath>
#include <cstdio>
#include "src/config/robot_config.hpp"
#include "src/kinematics/chain.hpp"
int main(int, char** argv) {
  // Six revolute joints on one vertical line, 0.1 m apart, and a 0.2 m tool: the tip at z = 0.8 m.
  pcnl::kin::ChainParams p;
  for (auto& j : p.joints) j.d = 0.1;
  p.tool.length = 0.2;
  pcnl::kin::ChainState s;
  pcnl::kin::Chain(p).forward(pcnl::kin::Joints::Zero(), 0.05, s);
  const pcnl::config::RobotConfig robot = pcnl::config::load_robot_config(argv[1]);  // toml++
  std::printf("tip %.6f %.6f %.6f, model %s\n", s.tip.x(), s.tip.y(), s.tip.z(), robot.model.c_str());
  return std::abs(s.tip.z() - 0.8) < 1e-12 ? 0 : 1;
}
)";
  // The flags a consumer on the target gets; the staged include and library directories from
  // the same file's variables, first, because the tree is not at its prefix yet.
  const std::string pc = "PKG_CONFIG_PATH='" + (dest() / "usr/lib/pkgconfig").string() + "' pkg-config ";
  const Result flags = sh(pc + "--cflags --libs pcnl");
  ASSERT_EQ(flags.status, 0) << flags.out;
  EXPECT_EQ(flags.out.rfind("-I/usr/include/pcnl ", 0), 0u) << flags.out;
  EXPECT_TRUE(has(flags.out, "-lpcnl -pthread")) << flags.out;
  const Result inc = sh(pc + "--variable=includedir pcnl"), lib = sh(pc + "--variable=libdir pcnl");
  ASSERT_EQ(inc.out, "/usr/include\n");
  ASSERT_EQ(lib.out, "/usr/lib\n");
  const std::string staged = "-I'" + dest().string() + "/usr/include/pcnl' -L'" + dest().string() + "/usr/lib' ";
  const Result cc = sh("cd '" + work().string() + "' && g++ -std=c++20 consumer.cpp " + staged + "$(" + pc +
                       "--cflags --libs pcnl) -o consumer");
  ASSERT_EQ(cc.status, 0) << cc.out;
  const Result run = sh("'" + (work() / "consumer").string() + "' '" + (dest() / "etc/pcnl/meca500.toml").string() + "'");
  EXPECT_EQ(run.status, 0) << run.out;
  EXPECT_TRUE(has(run.out, "tip 0.000000 0.000000 0.800000, model Meca500")) << run.out;
}

TEST_F(MakeInstall, AnInstalledToolRunsAndFindsItsScriptOutsideTheRepository) {
  const std::string bin = emulator() + "'" + (dest() / "usr/bin").string(), w = work().string();
  const Result help = sh("cd '" + w + "' && " + bin + "/pcnl-ik' --help");
  EXPECT_EQ(help.status, 0) << help.out;
  std::ofstream demo(work() / "demo.csv");
  demo << "t_s,x_m,y_m,z_m\n";
  for (int i = 0; i <= 100; ++i) demo << i << ",0.2,0," << 0.1 - i * 0.0005 << '\n';
  demo.close();
  const Result built =
      sh("cd '" + w + "' && " + bin + "/pcnl-field' build --demos demo.csv --out demo.field --resolution 6 --config '" +
         (dest() / "etc/pcnl/field.toml").string() + "'");
  ASSERT_EQ(built.status, 0) << built.out;
  if (sh("test -x /usr/bin/python3 || command -v python3").status != 0) GTEST_SKIP() << "no python3: the plot script not run";
  // Result from a directory without tools/: only the installed copy can be found.
  const Result plot = sh("cd '" + w + "' && " + bin + "/pcnl-field' plot demo.field --out slice.png");
  const std::string script = dest().string() + "/usr/share/pcnl/pcnl-field/plot_slice.py";
  if (plot.status == 0) {
    EXPECT_TRUE(fs::exists(work() / "slice.png")) << plot.out;
  } else {
    // Without matplotlib the installed script starts and stops at its import, naming itself.
    EXPECT_TRUE(has(plot.out, "File \"" + script + "\"")) << plot.out;
    EXPECT_TRUE(has(plot.out, "matplotlib")) << plot.out;
  }
  EXPECT_FALSE(has(plot.out, "can't open file")) << plot.out;
}

TEST_F(MakeInstall, UninstallLeavesNoFile) {
  const fs::path d = tmp_ / "uninstall";
  const Result in = install(d);
  ASSERT_EQ(in.status, 0) << in.out;
  ASSERT_EQ(files_under(d).size(), expected_files().size());
  const Result out = make("uninstall PREFIX=/usr DESTDIR='" + d.string() + "'");
  ASSERT_EQ(out.status, 0) << out.out;
  for (const std::string& f : files_under(d)) ADD_FAILURE() << f << " left after uninstall";
  for (const char* dir : {"usr/include/pcnl", "usr/share/pcnl", "etc/pcnl"}) EXPECT_FALSE(fs::exists(d / dir)) << dir;
  EXPECT_TRUE(fs::exists(d / "usr/bin")) << "a shared directory is not uninstall's to remove";
}

TEST_F(MakeInstall, AnEditedConfigIsKeptByReinstallAndUninstall) {
  const fs::path d = tmp_ / "edited";
  ASSERT_EQ(install(d).status, 0);
  const fs::path safety = d / "etc/pcnl/safety.toml";
  std::ofstream(safety, std::ios::app) << "# edited on site\n";
  const std::string edited = text(safety);
  const Result again = install(d);
  ASSERT_EQ(again.status, 0) << again.out;
  EXPECT_TRUE(has(again.out, "kept the edited " + safety.string() + "; the shipped version is " + safety.string() + ".new"))
      << again.out;
  EXPECT_EQ(text(safety), edited);
  EXPECT_EQ(text(safety.string() + ".new"), text(root() / "config/safety.toml"));
  const Result out = make("uninstall PREFIX=/usr DESTDIR='" + d.string() + "'");
  ASSERT_EQ(out.status, 0) << out.out;
  EXPECT_TRUE(has(out.out, "kept the edited " + safety.string())) << out.out;
  EXPECT_EQ(files_under(d), std::set<std::string>{"etc/pcnl/safety.toml"});
}

TEST_F(MakeInstall, ARelativePrefixIsRefusedBeforeAnythingIsWritten) {
  const fs::path d = tmp_ / "refused";
  const Result r = make("install PREFIX=usr DESTDIR='" + d.string() + "'");
  EXPECT_NE(r.status, 0);
  EXPECT_TRUE(has(r.out, "PREFIX=usr is not an absolute path")) << r.out;
  EXPECT_FALSE(fs::exists(d));
  const Result s = make("uninstall PREFIX=/usr/local/ DESTDIR='" + d.string() + "'");
  EXPECT_NE(s.status, 0);
  EXPECT_TRUE(has(s.out, "PREFIX=/usr/local/: no trailing slash")) << s.out;
}

}  // namespace
