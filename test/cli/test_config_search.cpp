// The one search order of the tools' config files (tools/common/cli: find_config): the file given
// with its option, else $PCNL_CONFIG_DIR, /etc/pcnl, then config/ under the working directory;
// a file found nowhere is an error naming every place looked in. Run from the repository's root
// (config/ is there); the installed tools run from / are test_install.cpp's.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "tools/common/cli.hpp"

namespace {

namespace fs = std::filesystem;
using pcnl::cli::find_config;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// Sets PCNL_CONFIG_DIR (or unsets it for nullopt) for one test, restoring it after.
class ConfigSearch : public ::testing::Test {
 protected:
  void SetUp() override {
    if (const char* v = std::getenv("PCNL_CONFIG_DIR")) saved_ = v;
    dir_ = fs::path(::testing::TempDir()) / ("pcnl-config-search-" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (saved_) {
      setenv("PCNL_CONFIG_DIR", saved_->c_str(), 1);
    } else {
      unsetenv("PCNL_CONFIG_DIR");
    }
  }
  static std::string refusal(const std::optional<std::string>& given, const std::string& name) {
    try {
      find_config("test", given, "config", name);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(found)";
  }
  /// Skips when an installed /etc/pcnl holds `name`: it would be found before config/.
  static bool installed(const std::string& name) { return fs::exists(fs::path(pcnl::cli::kSystemConfigDir) / name); }

  std::optional<std::string> saved_;
  fs::path dir_;
};

// GIVEN a file given with the option WHEN searched THEN it is used as it is, whatever PCNL_CONFIG_DIR holds.
TEST_F(ConfigSearch, AGivenFileIsUsedAsItIs) {
  std::ofstream(dir_ / "meca500.toml") << "# another\n";
  setenv("PCNL_CONFIG_DIR", dir_.c_str(), 1);
  EXPECT_EQ(find_config("test", std::string("config/safety.toml"), "config", "meca500.toml"), "config/safety.toml");
}

// GIVEN PCNL_CONFIG_DIR holding the file WHEN searched THEN that one is taken, before /etc/pcnl and config/.
TEST_F(ConfigSearch, PcnlConfigDirComesFirst) {
  std::ofstream(dir_ / "meca500.toml") << "# site copy\n";
  setenv("PCNL_CONFIG_DIR", dir_.c_str(), 1);
  EXPECT_EQ(find_config("test", std::nullopt, "config", "meca500.toml"), (dir_ / "meca500.toml").string());
}

// GIVEN PCNL_CONFIG_DIR without the file WHEN searched THEN the search goes on to the repository's config/.
TEST_F(ConfigSearch, AFileMissingFromPcnlConfigDirIsLookedForFurther) {
  if (installed("meca500.toml")) GTEST_SKIP() << "/etc/pcnl/meca500.toml is installed here: it would be taken";
  setenv("PCNL_CONFIG_DIR", dir_.c_str(), 1);
  EXPECT_EQ(find_config("test", std::nullopt, "config", "meca500.toml"), "config/meca500.toml");
  unsetenv("PCNL_CONFIG_DIR");
  EXPECT_EQ(find_config("test", std::nullopt, "config", "scenarios/phantom.toml"), "config/scenarios/phantom.toml");
}

// GIVEN a name found nowhere WHEN searched THEN the error names every place looked in, in order.
TEST_F(ConfigSearch, AFileFoundNowhereNamesEveryPlaceLookedIn) {
  if (installed("nowhere.toml")) GTEST_SKIP() << "a nowhere.toml is installed in /etc/pcnl here: it would be found";
  setenv("PCNL_CONFIG_DIR", dir_.c_str(), 1);
  const std::string why = refusal(std::nullopt, "nowhere.toml");
  const std::string looked = "looked in " + (dir_ / "nowhere.toml").string() + ", /etc/pcnl/nowhere.toml, config/nowhere.toml";
  EXPECT_TRUE(has(why, "nowhere.toml: no such config file; " + looked)) << why;
  EXPECT_TRUE(has(why, "(from the working directory " + fs::current_path().string() + ")")) << why;
  EXPECT_TRUE(has(why, "give --config FILE or set PCNL_CONFIG_DIR")) << why;
  unsetenv("PCNL_CONFIG_DIR");
  EXPECT_TRUE(has(refusal(std::nullopt, "nowhere.toml"), "($PCNL_CONFIG_DIR is not set)"));
}

// GIVEN a given file that does not exist WHEN searched THEN refused, saying the search order was not used.
TEST_F(ConfigSearch, AMissingGivenFileIsRefusedWithoutSearching) {
  const std::string why = refusal(std::string("no/such.toml"), "meca500.toml");
  EXPECT_TRUE(has(why, "--config no/such.toml: cannot open the file: it does not exist (looked only there")) << why;
}

}  // namespace
