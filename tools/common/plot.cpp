#include "tools/common/plot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include "tools/common/cli.hpp"

extern char** environ;

namespace pcnl::cli {

namespace {

constexpr const char* kInstallHint = "make deps, or apt-get install python3-matplotlib";

/// The outcome of one child process: spawn_errno is set when it could not start at all.
struct Exit {
  int spawn_errno = 0;
  int status = 0;  // as waitpid reports it
};

/// Runs argv[0] (found on PATH) with argv, without a shell; `quiet` sends its output to
/// /dev/null. Blocks until it exits.
Exit spawn_and_wait(const std::vector<std::string>& args, bool quiet) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (quiet) {
    posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  }
  std::fflush(nullptr);  // what the tool printed comes before what the script prints
  pid_t pid = 0;
  Exit e;
  e.spawn_errno = posix_spawnp(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (e.spawn_errno != 0) return e;
  while (waitpid(pid, &e.status, 0) < 0) {
    if (errno != EINTR) {
      e.spawn_errno = errno;
      break;
    }
  }
  return e;
}

std::string describe(const Exit& e) {
  if (e.spawn_errno != 0) return std::string("could not run: ") + std::strerror(e.spawn_errno);
  if (WIFSIGNALED(e.status)) return "killed by signal " + std::to_string(WTERMSIG(e.status));
  return "exited with status " + std::to_string(WEXITSTATUS(e.status));
}

bool succeeded(const Exit& e) { return e.spawn_errno == 0 && WIFEXITED(e.status) && WEXITSTATUS(e.status) == 0; }

}  // namespace

Plot::Plot(std::string tool, std::string script) : tool_(std::move(tool)), script_(std::move(script)) {}

Plot::~Plot() {
  std::error_code ec;  // a directory that cannot be removed is left in /tmp, not an error
  if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
}

bool Plot::available() {
  if (available_ >= 0) return available_ == 1;
  const Exit e = spawn_and_wait({python3(), "-c", "import matplotlib"}, true);
  available_ = succeeded(e) ? 1 : 0;
  if (e.spawn_errno == ENOENT) {
    std::fprintf(stderr, "%s: no plots: python3 is not installed (make deps, or apt-get install python3 python3-matplotlib)\n",
                 tool_.c_str());
  } else if (!available_) {
    std::fprintf(stderr, "%s: no plots: python3 with matplotlib is not installed (%s)\n", tool_.c_str(), kInstallHint);
  }
  return available_ == 1;
}

std::string Plot::data_dir() {
  if (dir_.empty()) {
    std::error_code ec;
    const std::filesystem::path tmp = std::filesystem::temp_directory_path(ec);
    std::string tmpl = ((ec ? std::filesystem::path("/tmp") : tmp) / (tool_ + "-XXXXXX")).string();
    if (mkdtemp(tmpl.data()) == nullptr) {
      throw std::runtime_error("plot: cannot create a temporary directory " + tmpl + ": " + std::strerror(errno));
    }
    dir_ = tmpl;
  }
  return dir_.string();
}

Plot::Outcome Plot::run(const std::vector<std::string>& args) {
  if (!available()) return Outcome::unavailable;
  const std::string script = script_path(script_);
  std::vector<std::string> argv = {python3(), script};
  argv.insert(argv.end(), args.begin(), args.end());
  const Exit e = spawn_and_wait(argv, false);
  if (succeeded(e)) return Outcome::drawn;
  std::fprintf(stderr, "%s: plotting failed: %s %s\n", tool_.c_str(), script.c_str(), describe(e).c_str());
  return Outcome::failed;
}

void make_directories(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir + ": cannot create the directory: " + ec.message());
}

}  // namespace pcnl::cli
