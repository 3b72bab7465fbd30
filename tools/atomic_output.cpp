#include "tools/atomic_output.h"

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
  if (fs::is_directory(p, ec)) throw Failure(path_ + ": is a directory, expected an output file name");
  fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir, ec)) throw Failure(path_ + ": cannot write: folder " + dir.string() + " does not exist");
  // Keep the extension last so writers that choose a format by name still see it.
  temp_ = (dir / ("." + p.stem().string() + ".part" + std::to_string(getpid()) + p.extension().string())).string();
  add_pending(temp_);
  file_ = std::fopen(temp_.c_str(), "wb");
  if (!file_) {
    int e = errno;
    remove_pending(slot_of(temp_));
    throw Failure(path_ + ": cannot write: " + std::strerror(e));
  }
}

AtomicOutput::~AtomicOutput() {
  if (file_ && file_ != stdout) std::fclose(file_);
  if (!committed_ && !temp_.empty()) {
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
  if (file_) {
    bool bad = std::fflush(file_) != 0 || std::ferror(file_);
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
