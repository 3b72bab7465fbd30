// Conformance: `feri dump` of every .fap file equals its expected dump byte for byte, for
// the shared vectors written by other tools (../shared/conformance, when present) and for
// our own vectors in tests/vectors. Bad vectors give the expected error message.
#include <algorithm>
#include <set>

#include "test_util.h"

using namespace feri_test;

namespace {

std::vector<fs::path> files_with(const fs::path& dir, const std::string& ext) {
  std::vector<fs::path> v;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ext) v.push_back(e.path());
  std::sort(v.begin(), v.end());
  return v;
}

// The first line where two texts differ, for a readable failure.
std::string first_difference(const std::string& got, const std::string& want) {
  auto g = lines_of(got), w = lines_of(want);
  for (size_t i = 0; i < std::max(g.size(), w.size()); ++i) {
    std::string a = i < g.size() ? g[i] : "<end>", b = i < w.size() ? w[i] : "<end>";
    if (a != b) return "line " + std::to_string(i + 1) + ":\n  got:  " + a.substr(0, 300) + "\n  want: " + b.substr(0, 300);
  }
  return "line ends or the final newline differ";
}

// Runs `feri dump` on every .fap in fap_dir and compares with expected_dir/<stem>.tsv.
// Returns the number of files compared.
int check_dumps(const fs::path& fap_dir, const fs::path& expected_dir) {
  int n = 0;
  for (const fs::path& f : files_with(fap_dir, ".fap")) {
    SCOPED_TRACE(f.string());
    fs::path want = expected_dir / (f.stem().string() + ".tsv");
    if (!fs::exists(want)) {
      ADD_FAILURE() << "no expected dump " << want;
      continue;
    }
    Result r = run(feri() + " dump " + q(f.string()));
    EXPECT_EQ(r.code, 0) << r.err;
    std::string expected = slurp(want);
    EXPECT_TRUE(r.out == expected) << "feri dump differs from " << want << " at " << first_difference(r.out, expected);
    ++n;
  }
  return n;
}

}  // namespace

TEST(Conformance, SharedVectorsDumpExactly) {
  fs::path shared = fs::path(FERI_SHARED_DIR) / "conformance";
  if (!fs::is_directory(shared / "fap"))
    GTEST_SKIP() << shared << " is absent (no ../shared on this machine): shared conformance vectors skipped";
  int n = check_dumps(shared / "fap", shared / "expected");
  EXPECT_GE(n, 11);
}

TEST(Conformance, OwnVectorsDumpExactly) {
  fs::path dir = FERI_TEST_VECTORS;
  int n = check_dumps(dir, dir);
  EXPECT_GE(n, 15);
  // Every expected dump has its vector.
  for (const fs::path& t : files_with(dir, ".tsv"))
    EXPECT_TRUE(fs::exists(dir / (t.stem().string() + ".fap"))) << t << " has no .fap";
}

// The diagnostic the library gives for a file, with `shown` as its name (the path that
// feri would print when run in tests/vectors); empty when the file reads.
std::string library_error(const fs::path& f, const std::string& shown, bool strict) {
  fap::ReadOptions o;
  o.strict = strict;
  o.on_warning = [](const fap::Diagnostic&) {};
  try {
    fap::read_stream(f.string(), o);
  } catch (const fap::ParseError& e) {
    std::string s = e.what();
    if (s.rfind(f.string(), 0) == 0) s.replace(0, f.string().size(), shown);
    return s;
  }
  return "";
}

// bad/<name>.fap is refused with the message in bad/<name>.expected, in both modes;
// bad/strict/<name>.fap is valid with warnings but refused in strict mode. Checked through
// the library in both modes and through `feri check` (exit 1, or 3 and 1 with --strict).
// Paths in the messages are relative to tests/vectors, where feri runs.
TEST(Conformance, BadVectorsGiveTheExpectedMessage) {
  fs::path dir = FERI_TEST_VECTORS;
  int n = 0;
  for (const char* sub : {"bad", "bad/strict"}) {
    bool strict_only = std::string(sub) == "bad/strict";
    for (const fs::path& f : files_with(dir / sub, ".fap")) {
      std::string rel = std::string(sub) + "/" + f.filename().string();
      SCOPED_TRACE(rel);
      fs::path exp = f;
      exp.replace_extension(".expected");
      ASSERT_TRUE(fs::exists(exp)) << "no " << exp;
      std::string want = lines_of(slurp(exp)).at(0);
      std::string strict = library_error(f, rel, true);
      std::string lenient = library_error(f, rel, false);
      std::string cd = "cd " + q(dir.string()) + " && ";
      if (strict_only) {
        EXPECT_NE(strict.find(want), std::string::npos) << "got:\n" << strict << "\nexpected:\n" << want;
        EXPECT_EQ(lenient, "");
        Result r = run(cd + feri() + " check " + q(rel) + " && " + feri() + " check --strict " + q(rel));
        EXPECT_EQ(r.code, 3) << r.err;
        // The same text, as a warning.
        std::string warning = want;
        auto at = warning.find(": error: ");
        ASSERT_NE(at, std::string::npos);
        warning.replace(at, 9, ": warning: ");
        auto sm = warning.find(" (strict mode)");
        ASSERT_NE(sm, std::string::npos);
        warning.erase(sm, 14);
        EXPECT_NE(r.err.find(warning), std::string::npos) << "stderr:\n" << r.err << "expected:\n" << warning;
      } else {
        EXPECT_NE(lenient.find(want), std::string::npos) << "got:\n" << lenient << "\nexpected:\n" << want;
        EXPECT_FALSE(strict.empty());
        Result r = run(cd + feri() + " check " + q(rel));
        EXPECT_EQ(r.code, 1) << r.err;
        EXPECT_NE(r.err.find(want), std::string::npos) << "stderr:\n" << r.err << "expected:\n" << want;
      }
      ++n;
    }
  }
  EXPECT_GE(n, 30);
}

// Every own vector reads in strict mode unless it shows a deviation on purpose.
TEST(Conformance, OwnVectorsAreCleanUnlessNamedForAWarning) {
  const std::set<std::string> with_warning = {"greta69", "no_name", "count_mismatch", "bom"};
  for (const fs::path& f : files_with(FERI_TEST_VECTORS, ".fap")) {
    SCOPED_TRACE(f.string());
    std::string stem = f.stem().string();
    if (with_warning.count(stem))
      EXPECT_NE(library_error(f, stem, true), "");
    else
      EXPECT_EQ(library_error(f, stem, true), "");
  }
}
