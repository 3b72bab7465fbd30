// A video named on the command line, where "-" is standard input copied once into an
// unnamed temporary file, for commands that read their video more than once (train, eval).
#pragma once

#include <string>

namespace feri::tools {

class VideoInput {
 public:
  // Throws Failure naming the user's path: no such file, or standard input that is a
  // terminal, empty or cannot be copied.
  explicit VideoInput(std::string user_path);
  ~VideoInput();
  VideoInput(const VideoInput&) = delete;
  VideoInput& operator=(const VideoInput&) = delete;

  // The path to open: the user's, or /proc/self/fd/N for standard input.
  const std::string& path() const { return path_; }
  bool from_stdin() const { return fd_ >= 0; }
  // A message of the library's with the spool's path replaced by the user's "-".
  std::string user_message(std::string message) const;

 private:
  std::string user_, path_;
  int fd_ = -1;
};

}  // namespace feri::tools
