// libFuzzer target for the path-file reader (src/plan/planner.hpp load_path_file): any text, as
// a path file for the shipped phantom scenario, loads or is refused with a ConfigError naming
// the file (test/fuzz/config_target.hpp); a path that loads has 5 to 7 finite control points,
// the first on its entry (unless "free") and the last on its target. The reader takes a file
// name, so each input is written to one temporary file per process (on /dev/shm when there is
// one). Every "@HASH@" in the input becomes the scenario's hash, so that the seeds stay valid
// when the scenario changes and the fuzzer gets past the hash check. Runs from the repository
// root (`make fuzz`, `make test` replaying test/fuzz/regressions/path_file/).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "test/fuzz/config_target.hpp"

namespace {

using namespace pcnl::plan;

const Scenario& phantom() {
  static const Scenario s = [] {
    try {
      return load_scenario("config/scenarios/phantom.toml");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "path_file: %s (run from the repository root)\n", e.what());
      std::abort();
    }
  }();
  return s;
}

/// A file of this process's own, removed at exit.
const std::string& scratch_file() {
  static const std::string f = [] {
    const std::string dir =
        std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path().string();
    return dir + "/pcnl-fuzz-path-" + std::to_string(::getpid()) + ".toml";
  }();
  static const bool cleanup = [] { return std::atexit([] { std::remove(scratch_file().c_str()); }) == 0; }();
  (void)cleanup;
  return f;
}

void check(const PlannedPath& p, const Scenario& s) {
  if (p.control.size() < 5 || p.control.size() > 7) std::abort();
  for (const auto& c : p.control) {
    if (!c.allFinite()) std::abort();
  }
  const int ti = s.target_index(p.target);
  if (ti < 0 || (p.control.back() - s.targets[static_cast<std::size_t>(ti)].position).norm() > 1e-6) std::abort();
  if (p.entry == "free") return;
  const int ei = s.entry_index(p.entry);
  if (ei < 0 || (p.control.front() - s.entries[static_cast<std::size_t>(ei)].position).norm() > 1e-6) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const Scenario& s = phantom();
  return pcnl::fuzz::fuzz_config(data, size, [&s](std::string text, const std::string& name) {
    const std::string hash = hash_hex(s.hash);
    for (std::size_t at; (at = text.find("@HASH@")) != std::string::npos;) text.replace(at, 6, hash);
    const std::string& file = scratch_file();
    {
      std::ofstream out(file, std::ios::binary | std::ios::trunc);
      out << text;
    }
    // The reader names the file it was given: map it back to the name the property expects.
    try {
      check(load_path_file(file, s), s);
    } catch (const pcnl::config::ConfigError& e) {
      if (e.file() != file) std::abort();
      throw pcnl::config::ConfigError(name, e.key(), e.line(), e.column(), e.detail());
    }
  });
}
