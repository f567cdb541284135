// What the path-file and Pareto-file targets (test/fuzz/path_file.cpp, pareto_file.cpp) share:
// both readers take a file name and a scenario, so each input is written, with every "@HASH@"
// replaced by the shipped phantom scenario's hash (the seeds stay valid when the scenario
// changes, and the fuzzer gets past the hash check), to one temporary file per process (on
// /dev/shm when there is one), read against the phantom, and held to config_target.hpp's
// property; a path that loads must have 5 to 7 finite control points, the first on its entry
// (unless "free") and the last on its target. Runs from the repository root (`make fuzz`,
// `make test` replaying test/fuzz/regressions/<target>/).
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "src/config/config_error.hpp"
#include "src/plan/scenario.hpp"
#include "test/fuzz/config_target.hpp"

namespace pcnl::fuzz {

inline const plan::Scenario& phantom() {
  static const plan::Scenario s = [] {
    try {
      return plan::load_scenario("config/scenarios/phantom.toml");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz: %s (run from the repository root)\n", e.what());
      std::abort();
    }
  }();
  return s;
}

/// A file of this process's own, removed at exit.
inline const std::string& plan_scratch_file() {
  static const std::string f = [] {
    const std::string dir =
        std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path().string();
    return dir + "/pcnl-fuzz-plan-" + std::to_string(::getpid()) + ".toml";
  }();
  static const bool cleanup = [] { return std::atexit([] { std::remove(plan_scratch_file().c_str()); }) == 0; }();
  (void)cleanup;
  return f;
}

/// Aborts unless `control` is a path of the phantom from `entry` to `target` as loaded.
inline void check_path(const std::vector<plan::Vec3>& control, const std::string& entry, const std::string& target) {
  const plan::Scenario& s = phantom();
  if (control.size() < 5 || control.size() > 7) std::abort();
  for (const auto& c : control) {
    if (!c.allFinite()) std::abort();
  }
  const int ti = s.target_index(target);
  if (ti < 0 || (control.back() - s.targets[static_cast<std::size_t>(ti)].position).norm() > 1e-6) std::abort();
  if (entry == "free") return;
  const int ei = s.entry_index(entry);
  if (ei < 0 || (control.front() - s.entries[static_cast<std::size_t>(ei)].position).norm() > 1e-6) std::abort();
}

/// The input, its "@HASH@"s replaced, as a file for `read(file, phantom())`, under fuzz_config's
/// property (the reader names the scratch file: mapped back to the name the property expects).
template <class Read>
int fuzz_plan_file(const std::uint8_t* data, std::size_t size, Read read) {
  return fuzz_config(data, size, [&read](std::string text, const std::string& name) {
    const plan::Scenario& s = phantom();
    const std::string hash = plan::hash_hex(s.hash);
    for (std::size_t at; (at = text.find("@HASH@")) != std::string::npos;) text.replace(at, 6, hash);
    const std::string& file = plan_scratch_file();
    {
      std::ofstream out(file, std::ios::binary | std::ios::trunc);
      out << text;
    }
    try {
      read(file, s);
    } catch (const config::ConfigError& e) {
      if (e.file() != file) std::abort();
      throw config::ConfigError(name, e.key(), e.line(), e.column(), e.detail());
    }
  });
}

}  // namespace pcnl::fuzz
