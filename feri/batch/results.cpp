#include "feri/batch/results.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace feri::batch {

std::string to_json_line(const Result& r) {
  const nlohmann::ordered_json j = {{"row", r.row},       {"line", r.line},     {"status", r.status},
                            {"seconds", std::round(r.seconds * 1000) / 1000},
                            {"frames", r.frames}, {"output", r.output}, {"error", r.error},
                            {"inputs", r.inputs}};
  // Invalid UTF-8 in a path or message is replaced, not thrown: a result is always written.
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

ResultsFile::ResultsFile(const std::filesystem::path& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0666);
  if (fd_ < 0) throw std::runtime_error(path.string() + ": cannot open the results file: " + std::strerror(errno));
}

ResultsFile::~ResultsFile() {
  if (fd_ >= 0) ::close(fd_);
}

void ResultsFile::append(const Result& r) {
  const std::string line = to_json_line(r);
  std::lock_guard lock(m_);
  const ssize_t n = ::write(fd_, line.data(), line.size());
  if (n != ssize_t(line.size()))
    throw std::runtime_error(path_.string() + ": cannot append to the results file: " +
                             (n < 0 ? std::strerror(errno) : "short write"));
}

}  // namespace feri::batch
