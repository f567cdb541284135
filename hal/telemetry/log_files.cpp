#include "hal/telemetry/log_files.hpp"

#include <fcntl.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace pcnl::hal {

namespace fs = std::filesystem;

namespace {

constexpr const char* kPrefix = "pcnld-";
constexpr const char* kExtension = ".log";
constexpr std::size_t kStampChars = 16;  // 20261218T070512Z

struct RunLog {
  RunLogId id;
  std::string name;
  std::uint64_t bytes = 0;
};

bool digits(const std::string& s, std::size_t from, std::size_t count) {
  if (from + count > s.size()) return false;
  for (std::size_t i = from; i < from + count; ++i)
    if (s[i] < '0' || s[i] > '9') return false;
  return true;
}

// The run logs in `dir`, oldest start first (regular files only: a link or a directory of a
// matching name is not a log).
std::vector<RunLog> list_run_logs(const fs::path& dir) {
  std::vector<RunLog> logs;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    RunLog l;
    l.name = it->path().filename().string();
    std::error_code sec;
    if (!parse_run_log_name(l.name, l.id) || !it->is_regular_file(sec) || it->is_symlink(sec)) continue;
    l.bytes = it->file_size(sec);
    if (sec) l.bytes = 0;
    logs.push_back(std::move(l));
  }
  std::sort(logs.begin(), logs.end(), [](const RunLog& a, const RunLog& b) { return a.id < b.id; });
  return logs;
}

// Creates dir/name if no file of that name exists; false when one does. Throws on any other failure.
bool create_exclusive(const fs::path& file) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
  if (fd >= 0) {
    ::close(fd);
    return true;
  }
  if (errno == EEXIST) return false;
  throw std::runtime_error(file.string() + ": cannot create the log (" + std::strerror(errno) + ")");
}

// `latest` → name, by a rename over the old link (a reader sees the old link or the new one).
void point_latest(const fs::path& dir, const std::string& name, std::vector<std::string>& problems) {
  const fs::path link = dir / kLatestLink;
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(link, ec);
  if (fs::exists(st) && !fs::is_symlink(st)) {
    problems.push_back(link.string() + ": not replaced by the link to " + name + " (it is not a symbolic link)");
    return;
  }
  const fs::path tmp = dir / (std::string(".") + kLatestLink + "." + std::to_string(::getpid()) + ".tmp");
  fs::remove(tmp, ec);
  if (::symlink(name.c_str(), tmp.c_str()) != 0 || ::rename(tmp.c_str(), link.c_str()) != 0) {
    problems.push_back(link.string() + ": cannot point it at " + name + " (" + std::strerror(errno) + ")");
    fs::remove(tmp, ec);
  }
}

// Oldest first while the run logs take more than keep_bytes; never `current`, never `failed`.
void apply_retention(const fs::path& dir, const std::vector<RunLog>& logs, const std::string& current, std::uint64_t keep_bytes,
                     RunLogStart& out) {
  std::uint64_t total = 0;
  for (const RunLog& l : logs) total += l.bytes;
  for (const RunLog& l : logs) {
    if (total <= keep_bytes) break;
    if (l.name == current || l.name == out.last_failed) continue;
    std::error_code ec;
    if (!fs::remove(dir / l.name, ec) && ec) {
      out.problems.push_back((dir / l.name).string() + ": cannot remove it for retention (" + ec.message() + ")");
      continue;
    }
    fs::remove(dir / (l.name + kClosedSuffix), ec);
    total -= l.bytes;
    out.removed.push_back(l.name);
    out.removed_bytes += l.bytes;
  }
  out.kept_bytes = total;
}

}  // namespace

std::string run_log_name(std::int64_t unix_ns, int n) {
  const time_t secs = static_cast<time_t>(unix_ns >= 0 ? unix_ns / 1'000'000'000 : (unix_ns + 1) / 1'000'000'000 - 1);
  tm utc{};
  gmtime_r(&secs, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", &utc);
  return std::string(kPrefix) + stamp + (n >= 2 ? "_" + std::to_string(n) : "") + kExtension;
}

bool parse_run_log_name(const std::string& name, RunLogId& id) {
  const std::size_t p = std::strlen(kPrefix), e = std::strlen(kExtension);
  if (name.size() < p + kStampChars + e || name.compare(0, p, kPrefix) != 0 || name.compare(name.size() - e, e, kExtension) != 0)
    return false;
  const std::string stamp = name.substr(p, kStampChars);
  if (!digits(stamp, 0, 8) || stamp[8] != 'T' || !digits(stamp, 9, 6) || stamp[15] != 'Z') return false;
  const std::string rest = name.substr(p + kStampChars, name.size() - p - kStampChars - e);
  int n = 1;
  if (!rest.empty()) {  // "_N", N ≥ 2 without leading zeros
    if (rest.size() < 2 || rest.size() > 7 || rest[0] != '_' || rest[1] == '0' || !digits(rest, 1, rest.size() - 1)) return false;
    n = std::stoi(rest.substr(1));
    if (n < 2) return false;
  }
  id.stamp = stamp;
  id.n = n;
  return true;
}

RunLogStart start_run_log(const std::string& dir_name, std::int64_t unix_ns, std::uint64_t keep_bytes) {
  const fs::path dir = dir_name.empty() ? fs::path(".") : fs::path(dir_name);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error(dir.string() + ": cannot create the log directory (" + ec.message() + ")");
  RunLogStart out;
  std::string name;
  for (int n = 1;; ++n) {
    if (n > 999999) throw std::runtime_error(dir.string() + ": no free log name for " + run_log_name(unix_ns));
    name = run_log_name(unix_ns, n);
    if (create_exclusive(dir / name)) break;
  }
  out.file = (dir / name).string();
  const std::vector<RunLog> logs = list_run_logs(dir);
  for (auto it = logs.rbegin(); it != logs.rend(); ++it)
    if (it->name != name && !closed_cleanly((dir / it->name).string())) {
      out.last_failed = it->name;
      break;
    }
  point_latest(dir, name, out.problems);
  apply_retention(dir, logs, name, keep_bytes, out);
  return out;
}

RunLogStart start_run_log(const std::string& dir, std::uint64_t keep_bytes) {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return start_run_log(dir, std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec, keep_bytes);
}

bool mark_clean_close(const std::string& file, const std::string& summary, std::string& error) {
  const std::string mark = file + kClosedSuffix;
  std::ofstream out(mark, std::ios::trunc);
  out << summary << '\n';
  out.close();
  if (!out) {
    error = mark + ": cannot write the clean-close mark (" + std::strerror(errno) + ")";
    return false;
  }
  return true;
}

bool closed_cleanly(const std::string& file) {
  std::error_code ec;
  return fs::exists(file + kClosedSuffix, ec);
}

}  // namespace pcnl::hal
