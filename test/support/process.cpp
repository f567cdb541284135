#include "test/support/process.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace pcnl::testing {

ChildProcess::ChildProcess(const std::vector<std::string>& argv) {
  int p[2];
  if (pipe(p) != 0) return;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(p[1], 1);
    close(p[0]);
    close(p[1]);
    std::vector<char*> a;
    for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    execv(a[0], a.data());
    _exit(127);
  }
  close(p[1]);
  if (pid < 0) {
    close(p[0]);
    return;
  }
  pid_ = pid;
  out_ = p[0];
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    int status;
    waitpid(pid_, &status, 0);
  }
  if (out_ >= 0) close(out_);
}

std::string ChildProcess::read_line(double timeout_s) {
  for (int waited = 0; waited < timeout_s * 1000;) {
    const auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      return line;
    }
    pollfd p{out_, POLLIN, 0};
    if (poll(&p, 1, 50) == 1) {
      char b[256];
      const ssize_t r = read(out_, b, sizeof b);
      if (r <= 0) return "";
      buf_.append(b, static_cast<std::size_t>(r));
    } else {
      waited += 50;
    }
  }
  return "";
}

ToolRun run_tool(const std::string& tool, const std::string& args, const std::string& stdin_text) {
  const std::string cmd = bin_dir() + "/" + tool + " " + args;
  return stdin_text.empty() ? run_shell(cmd + " </dev/null") : run_shell("printf '" + stdin_text + "' | " + cmd);
}

ToolRun run_shell(const std::string& command) {
  ToolRun r;
  FILE* p = popen(("(" + command + ") 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int raw = pclose(p);
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return r;
}

std::string bin_dir() {
  const char* d = std::getenv("PCNL_BIN_DIR");
  return d ? d : "build/release/bin";
}

}  // namespace pcnl::testing
