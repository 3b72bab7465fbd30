#include "tools/atomic_output.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <set>

#include "tools/commands.h"

namespace feri::tools {
namespace {

// Pending temporary files, as fixed buffers so the signal handler can unlink them.
constexpr int kMaxPending = 16;
char g_pending[kMaxPending][4096];
std::atomic<bool> g_used[kMaxPending];
std::mutex g_mutex;

int add_pending(const std::string& p) {
  std::lock_guard lock(g_mutex);
  for (int i = 0; i < kMaxPending; ++i)
    if (!g_used[i]) {
      std::snprintf(g_pending[i], sizeof g_pending[i], "%s", p.c_str());
      g_used[i] = true;
      return i;
    }
  return -1;
}

void remove_pending(int i) {
  if (i >= 0) g_used[i] = false;
}

extern "C" void on_signal(int sig) {
  for (int i = 0; i < kMaxPending; ++i)
    if (g_used[i]) unlink(g_pending[i]);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

int slot_of(const std::string& temp) {
  for (int i = 0; i < kMaxPending; ++i)
    if (g_used[i] && temp == g_pending[i]) return i;
  return -1;
}

}  // namespace

void install_interrupt_cleanup() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

AtomicOutput::AtomicOutput(std::string path) : path_(std::move(path)) {
  if (path_ == "-") {
    file_ = stdout;
    return;
  }
  namespace fs = std::filesystem;
  fs::path p(path_);
  std::error_code ec;
  const fs::file_status st = fs::status(p, ec);
  if (fs::is_directory(st)) throw Failure(path_ + ": is a directory, expected an output file name");
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    direct_ = true;
    file_ = std::fopen(path_.c_str(), "wb");
    if (!file_) throw Failure(path_ + ": cannot write: " + std::strerror(errno));
    return;
  }
  fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir, ec)) throw Failure(path_ + ": cannot write: folder " + dir.string() + " does not exist");
  temp_ = (dir / ("." + p.stem().string() + ".part" + std::to_string(getpid()) + p.extension().string())).string();
  // An unnamed file in the target's folder where Linux allows it (O_TMPFILE): a process that
  // dies, even by SIGKILL, leaves nothing; commit() links it into place. Else a hidden name.
  int fd = -1;
#ifdef O_TMPFILE
  fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
#endif
  if (fd >= 0) {
    unnamed_ = true;
    file_ = fdopen(fd, "wb");
    if (!file_) ::close(fd);
  } else {
    add_pending(temp_);
    file_ = std::fopen(temp_.c_str(), "wb");
  }
  if (!file_) {
    int e = errno;
    if (!unnamed_) remove_pending(slot_of(temp_));
    throw Failure(path_ + ": cannot write: " + std::strerror(e));
  }
}

int AtomicOutput::fd() const { return fileno(file_); }

AtomicOutput::~AtomicOutput() {
  if (file_ && file_ != stdout) std::fclose(file_);
  if (!committed_ && !temp_.empty() && !unnamed_) {
    std::remove(temp_.c_str());
    remove_pending(slot_of(temp_));
  }
}

void AtomicOutput::commit() {
  if (file_ == stdout) {
    if (std::fflush(stdout) != 0) throw Failure("cannot write to standard output: " + std::string(std::strerror(errno)));
    committed_ = true;
    return;
  }
  if (direct_) {
    const bool bad = !file_ || std::fflush(file_) != 0 || std::ferror(file_);
    const int e = errno;
    if (file_) std::fclose(file_);
    file_ = nullptr;
    if (bad) throw Failure(path_ + ": write failed: " + std::strerror(e));
    committed_ = true;
    return;
  }
  if (file_) {
    bool bad = std::fflush(file_) != 0 || std::ferror(file_);
    if (unnamed_ && !bad) {
      // A name for the unnamed file (through /proc, as linkat's AT_EMPTY_PATH needs a
      // privilege), then the same rename as for a named one.
      add_pending(temp_);
      const std::string self = "/proc/self/fd/" + std::to_string(fileno(file_));
      if (linkat(AT_FDCWD, self.c_str(), AT_FDCWD, temp_.c_str(), AT_SYMLINK_FOLLOW) != 0 &&
          linkat(fileno(file_), "", AT_FDCWD, temp_.c_str(), AT_EMPTY_PATH) != 0) {
        const int e = errno;
        remove_pending(slot_of(temp_));
        std::fclose(file_);
        file_ = nullptr;
        throw Failure(path_ + ": cannot give the finished output its name: " + std::strerror(e));
      }
      unnamed_ = false;
    }
    bad |= std::fclose(file_) != 0;
    file_ = nullptr;
    if (bad) throw Failure(path_ + ": write failed: " + std::strerror(errno));
  }
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw Failure(path_ + ": cannot rename the finished output into place: " + std::strerror(errno));
  committed_ = true;
  remove_pending(slot_of(temp_));
}

}  // namespace feri::tools
