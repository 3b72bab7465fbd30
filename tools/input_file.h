// A file named on the command line, where "-" is standard input copied once into an unnamed
// temporary file: for readers that open by name or read more than once (train's and eval's
// video, render's --photo).
#pragma once

#include <string>

namespace feri::tools {

class InputFile {
 public:
  // Throws Failure naming the user's path: no such file, or standard input that is a
  // terminal, empty or cannot be copied.
  explicit InputFile(std::string user_path);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  // The path to open: the user's, or /proc/self/fd/N for standard input (no extension: the
  // readers go by content).
  const std::string& path() const { return path_; }
  bool from_stdin() const { return fd_ >= 0; }
  // A message of the library's with the spool's path replaced by the user's "-".
  std::string user_message(std::string message) const;

 private:
  std::string user_, path_;
  int fd_ = -1;
};

}  // namespace feri::tools
