// The results file of `feri batch`: one JSON object a line per job (row, line, status,
// seconds, frames, output, error, inputs), appended as each job ends. The files of several
// shards concatenate into one.
#pragma once

#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>

namespace feri::batch {

struct Result {
  int row = 0, line = 0;
  std::string status;  // "done", "skipped" (rendered before, same inputs), "failed"
  double seconds = 0;
  int64_t frames = 0;
  std::string output, error, inputs;
};

std::string to_json_line(const Result& r);  // one line, '\n' included

class ResultsFile {
 public:
  // Opened for appending (created when missing); throws std::runtime_error naming it.
  explicit ResultsFile(const std::filesystem::path& path);
  ~ResultsFile();
  ResultsFile(const ResultsFile&) = delete;
  ResultsFile& operator=(const ResultsFile&) = delete;

  // One write(2) per line with O_APPEND, so that lines of concurrent writers never
  // interleave on a local file system; safe from several threads.
  void append(const Result& r);
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  std::mutex m_;
};

}  // namespace feri::batch
