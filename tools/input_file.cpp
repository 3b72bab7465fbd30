#include "tools/input_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "tools/commands.h"

namespace feri::tools {
namespace {

// An unnamed file (O_TMPFILE) where the file system allows it, else a named one unlinked at
// once: either way nothing is left behind, even by SIGKILL.
int unnamed_temp_file() {
  const std::string dir = std::filesystem::temp_directory_path().string();
#ifdef O_TMPFILE
  const int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
#endif
  std::string name = dir + "/feri-stdin-XXXXXX";
  const int named = ::mkostemp(name.data(), O_CLOEXEC);
  if (named >= 0) ::unlink(name.c_str());
  return named;
}

// Copies standard input into an unnamed file; returns its descriptor.
int spool_stdin() {
  if (isatty(0)) throw Failure("-: standard input is a terminal: pipe a file into it (feri ... - < FILE)", 2);
  const int fd = unnamed_temp_file();
  if (fd < 0) throw Failure("-: cannot make a temporary file for standard input: " + std::string(std::strerror(errno)));
  const auto fail = [fd](const std::string& what) {
    const int e = errno;
    ::close(fd);
    throw Failure("-: " + what + (e ? ": " + std::string(std::strerror(e)) : ""));
  };
  char buf[1 << 16];
  size_t total = 0;
  for (ssize_t n; (n = ::read(0, buf, sizeof buf)) != 0;) {
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail("cannot read standard input");
    for (ssize_t done = 0; done < n;) {
      const ssize_t w = ::write(fd, buf + done, size_t(n - done));
      if (w < 0 && errno == EINTR) continue;
      if (w < 0) fail("cannot copy standard input to a temporary file");
      done += w;
    }
    total += size_t(n);
  }
  errno = 0;
  if (total == 0) fail("standard input is empty");
  return fd;
}

}  // namespace

InputFile::InputFile(std::string user_path) : user_(std::move(user_path)), path_(user_) {
  if (user_ != "-") {
    std::error_code ec;
    if (!std::filesystem::exists(user_, ec)) throw Failure(user_ + ": no such file");
    return;
  }
  fd_ = spool_stdin();
  // libav opens files by name: the spool is reached through /proc.
  path_ = "/proc/self/fd/" + std::to_string(fd_);
  if (::access(path_.c_str(), R_OK) != 0) {
    ::close(fd_);
    throw Failure("-: reading standard input more than once needs /proc: pass a file");
  }
}

InputFile::~InputFile() {
  if (fd_ >= 0) ::close(fd_);
}

std::string InputFile::user_message(std::string message) const {
  if (fd_ < 0) return message;
  for (size_t at = message.find(path_); at != std::string::npos; at = message.find(path_, at + user_.size()))
    message.replace(at, path_.size(), user_);
  return message;
}

}  // namespace feri::tools
