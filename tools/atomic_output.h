// Output files that appear only when complete: written to a temporary name beside the
// target and renamed on commit(). An error, an exception or an interrupt (SIGINT, SIGTERM)
// leaves no file behind.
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

  std::FILE* file() const { return file_; }      // open for writing (stdio)
  const std::string& temp_path() const { return temp_; }  // for writers that open by name (libav)
  const std::string& path() const { return path_; }
  void commit();  // flush, close, rename; throws on failure

 private:
  std::string path_, temp_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

}  // namespace feri::tools
