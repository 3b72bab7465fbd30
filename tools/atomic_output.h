// Output files that appear only when complete: written to an unnamed temporary file in the
// target's folder (O_TMPFILE; a hidden ".NAME.partPID" file where the file system lacks it)
// and given the target's name on commit(). An error, an exception, an interrupt (SIGINT,
// SIGTERM) and, with O_TMPFILE, even SIGKILL leave no file behind. A target that exists and
// is not a regular file (/dev/null, a named pipe, /dev/stdout) is written directly: renaming
// over it would replace the device or the pipe with a regular file.
#pragma once

#include <cstdio>
#include <string>

namespace feri::tools {

// Call once at start-up: removes every pending temporary file on SIGINT/SIGTERM, then exits.
void install_interrupt_cleanup();

class AtomicOutput {
 public:
  // path "-" means standard output (written directly; nothing to rename).
  explicit AtomicOutput(std::string path);
  ~AtomicOutput();  // removes the temporary file unless committed
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  std::FILE* file() const { return file_; }  // open for writing (stdio)
  int fd() const;  // the same file, for writers that take a descriptor (libav: VideoOptions::fd)
  const std::string& path() const { return path_; }
  void commit();  // flush, close, rename; throws on failure

 private:
  std::string path_, temp_;
  std::FILE* file_ = nullptr;
  bool committed_ = false, unnamed_ = false, direct_ = false;
};

}  // namespace feri::tools
