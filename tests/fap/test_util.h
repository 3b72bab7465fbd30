// Helpers shared by the fap tests: building .fap text, temporary folders, running feri.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <string>
#include <vector>

#include "fap/fap.h"

namespace fs = std::filesystem;

namespace feri_test {

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline void spit(const fs::path& p, std::string_view text) {
  std::ofstream out(p, std::ios::binary);
  out.write(text.data(), std::streamsize(text.size()));
  ASSERT_TRUE(out.good()) << "cannot write " << p;
}

// A mask line: flags for FAPs 1..n, 1 for the FAPs listed. `sep` between flags, no end.
inline std::string mask(std::initializer_list<int> on, int nflags = 68, const char* sep = " ") {
  std::vector<char> f(size_t(nflags), '0');
  for (int n : on) f[size_t(n - 1)] = '1';
  std::string s;
  for (int i = 0; i < nflags; ++i) {
    if (i) s += sep;
    s += f[size_t(i)];
  }
  return s;
}

// A temporary folder, removed with everything in it at the end of the scope.
class TempDir {
 public:
  TempDir() {
    std::string t = (fs::temp_directory_path() / "feri-test-XXXXXX").string();
    if (!mkdtemp(t.data())) throw std::runtime_error("mkdtemp failed");
    path_ = t;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

// Single-quotes a word for /bin/sh (file names hold spaces).
inline std::string q(const std::string& s) {
  std::string r = "'";
  for (char c : s) {
    if (c == '\'')
      r += "'\\''";
    else
      r += c;
  }
  return r + "'";
}

struct Result {
  int code = -1;
  std::string out, err;
};

// Runs a shell command line with stdout and stderr captured in files of a temporary folder.
inline Result run(const std::string& cmd) {
  TempDir t;
  std::string o = (t / "out").string(), e = (t / "err").string();
  int st = std::system(("(" + cmd + ") >" + q(o) + " 2>" + q(e)).c_str());
  Result r;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
  r.out = slurp(o);
  r.err = slurp(e);
  return r;
}

inline std::string feri() { return q(FERI_BIN); }

// Reads text, collecting the warnings instead of printing them.
struct Parsed {
  fap::Stream stream;
  std::vector<fap::Diagnostic> warnings;
};
inline Parsed parse(std::string_view text, bool strict = false, const std::string& name = "mem.fap") {
  Parsed p;
  fap::ReadOptions o;
  o.strict = strict;
  o.on_warning = [&p](const fap::Diagnostic& d) { p.warnings.push_back(d); };
  p.stream = fap::read_stream_from_memory(text, name, o);
  return p;
}

// The ParseError a text raises (a test failure and an empty diagnostic when none).
inline fap::Diagnostic error_of(std::string_view text, bool strict = false, const std::string& name = "bad.fap") {
  try {
    parse(text, strict, name);
  } catch (const fap::ParseError& e) {
    return e.diagnostic();
  }
  ADD_FAILURE() << "no error for:\n" << text.substr(0, 400);
  return {};
}

inline std::vector<std::string> lines_of(const std::string& s) {
  std::vector<std::string> v;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}

}  // namespace feri_test
