// What the batch command tests share: running a shell command, reading a file, writing a
// FAP file of a moving jaw.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace batch_test {

struct Outcome {
  int status = -1;
  std::string out;  // standard output and error
  bool ok() const { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }
  int code() const { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }
};

inline Outcome sh(const std::string& cmd) {
  Outcome r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.out.append(buf, n);
  r.status = pclose(p);
  return r;
}

inline std::string read(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// `frames` frames opening the jaw (FAP 3) and, with a second value, FAP 4; `phase` shifts
// the motion so that every file differs.
inline void write_fap(const std::filesystem::path& p, int frames, int phase) {
  std::ofstream o(p);
  o << "2.1 jaw 25 " << frames << "\n";
  std::string mask;
  for (int i = 1; i <= 68; ++i) mask.append(i > 1 ? " " : "").append(i == 3 || i == 4 ? "1" : "0");
  for (int k = 0; k < frames; ++k) o << mask << "\n" << k << " " << ((k + phase) % 20) * 20 << " " << (k % 7) * 10 << "\n";
}

}  // namespace batch_test
