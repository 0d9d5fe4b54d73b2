#include "reports/file_io.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace lamiflow::reports {

void write_file_atomic(const std::string& path, std::string_view text) {
  const std::string tmp = path + ".tmp";
  const auto fail = [&](const char* what, int err) {
    ::unlink(tmp.c_str());
    throw IoError("cannot write '" + path + "': " + what + ": " + std::strerror(err));
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    throw IoError("cannot write '" + path + "': cannot create '" + tmp + "': " + std::strerror(err));
  }
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      ::close(fd);
      fail("write", err);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 && errno != EINVAL) {  // EINVAL: a file that cannot be synced (special files)
    const int err = errno;
    ::close(fd);
    fail("fsync", err);
  }
  if (::close(fd) != 0) fail("close", errno);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) fail("rename", errno);
}

namespace {
const char* const k_run_files[] = {"resolved.toml", "results.h5", "summary.json", "results.pvd"};
const char* const k_run_folders[] = {"report", "vtk"};
}  // namespace

bool holds_run(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const char* f : k_run_files)
    if (fs::is_regular_file(fs::path(dir) / f, ec)) return true;
  for (const char* f : k_run_folders)
    if (fs::is_directory(fs::path(dir) / f, ec)) return true;
  return false;
}

void clear_run(const std::string& dir) {
  namespace fs = std::filesystem;
  const auto remove = [](const fs::path& p, bool folder) {
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(p, ec);
    if (ec || !fs::exists(st)) return;
    if (folder ? fs::is_directory(st) : !fs::is_directory(st)) {
      if (folder) fs::remove_all(p, ec);
      else fs::remove(p, ec);
      if (ec) throw IoError("cannot remove '" + p.string() + "' of the previous run: " + ec.message());
    }
  };
  for (const char* f : k_run_files) {
    remove(fs::path(dir) / f, false);
    remove(fs::path(dir) / (std::string(f) + ".tmp"), false);
  }
  for (const char* f : k_run_folders) remove(fs::path(dir) / f, true);
}

void fault_point(const char* name) {
  // Read once: the point's name and the call that kills (0: none).
  struct Plan {
    std::string name;
    long at = 0;
    long calls = 0;
    int signal = SIGKILL;
  };
  static Plan plan = [] {
    Plan p;
    const char* e = std::getenv("LAMIFLOW_FAULT_KILL");
    if (e == nullptr) return p;
    const std::string v = e;
    const auto colon = v.find(':');
    if (colon == std::string::npos) return p;
    p.name = v.substr(0, colon);
    char* end = nullptr;
    p.at = std::strtol(v.c_str() + colon + 1, &end, 10);
    const std::string sig = *end == ':' ? std::string(end + 1) : "";
    if (sig == "INT") p.signal = SIGINT;
    if (sig == "TERM") p.signal = SIGTERM;
    return p;
  }();
  if (plan.at <= 0 || plan.name != name) return;
  if (++plan.calls == plan.at) ::raise(plan.signal);
}

}  // namespace lamiflow::reports
