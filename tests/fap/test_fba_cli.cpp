// The FBA conformance streams (tests/vectors/fba: `feri dump` of each equals its .tsv) and
// the commands on FBA files: convert both ways, info, check, dump, recognised by the start
// code rather than the extension.
#include <gtest/gtest.h>

#include "tests/fap/test_util.h"

namespace {

using namespace feri_test;

const fs::path kFbaVectors = fs::path(FERI_TEST_VECTORS) / "fba";

TEST(FbaVectors, EveryStreamDumpsToItsExpectedFrames) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(kFbaVectors)) {
    if (e.path().extension() != ".fba") continue;
    ++n;
    fs::path tsv = e.path();
    tsv.replace_extension(".tsv");
    ASSERT_TRUE(fs::exists(tsv)) << tsv;
    Result r = run(feri() + " dump " + q(e.path().string()));
    ASSERT_EQ(r.code, 0) << e.path() << ": " << r.err;
    EXPECT_EQ(r.out, slurp(tsv)) << e.path();
  }
  EXPECT_GE(n, 20);
}

TEST(FbaVectors, SpecListsEveryStream) {
  const std::string spec = slurp(fs::path(FERI_SPEC_DIR) / "fba-format.md");
  for (const auto& e : fs::directory_iterator(kFbaVectors))
    if (e.path().extension() == ".fba") {
      EXPECT_NE(spec.find(e.path().stem().string()), std::string::npos) << e.path().stem() << " is not in spec/fba-format.md";
    }
}

TEST(FbaCli, ConvertBothWaysAndInspect) {
  TempDir t;
  const std::string src = (fs::path(FERI_TEST_VECTORS) / "basic.fap").string();
  const std::string fba = (t / "a.fba").string(), back = (t / "b.fap").string(), odd = (t / "c.txt").string();
  Result c = run(feri() + " convert " + q(src) + " -o " + q(fba) + " --fap-quant 0 --intra-every 2");
  ASSERT_EQ(c.code, 0) << c.err;
  ASSERT_EQ(slurp(fba).substr(0, 4), std::string("\0\0\1\xBA", 4));
  ASSERT_EQ(run(feri() + " convert " + q(fba) + " -o " + q(back)).code, 0);
  // Lossless: the same frames as the source (the dump's header line differs).
  auto body = [](const std::string& dump) { return dump.substr(dump.find('\n')); };
  Result a = run(feri() + " dump " + q(src)), b = run(feri() + " dump " + q(back));
  EXPECT_EQ(body(a.out), body(b.out));
  // Recognised by the start code, whatever the name.
  fs::copy_file(fba, odd);
  Result i = run(feri() + " info " + q(odd));
  ASSERT_EQ(i.code, 0) << i.err;
  EXPECT_NE(i.out.find("bitstream FBA"), std::string::npos) << i.out;
  EXPECT_NE(i.out.find("bit/s"), std::string::npos);
  EXPECT_NE(i.out.find("intra"), std::string::npos);
  Result j = run(feri() + " info --json " + q(odd));
  EXPECT_NE(j.out.find("\"predictive_planes\""), std::string::npos) << j.out;
  Result k = run(feri() + " check " + q(odd));
  EXPECT_EQ(k.code, 0) << k.err;
  Result s = run("cat " + q(odd) + " | " + feri() + " dump -");
  EXPECT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(body(s.out), body(a.out));
}

TEST(FbaCli, BadStreamsAreRefusedWithTheBitOffset) {
  TempDir t;
  const fs::path bad = t / "bad.fba";
  spit(bad, std::string("\0\0\1\xBA\x20", 5));  // a predictive plane first
  Result r = run(feri() + " check " + q(bad.string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("bit 32: a predictive plane before any intra plane [E25]"), std::string::npos) << r.err;
  const fs::path out = t / "out.fap";
  EXPECT_NE(run(feri() + " convert " + q(bad.string()) + " -o " + q(out.string())).code, 0);
  EXPECT_FALSE(fs::exists(out));
}

TEST(FbaCli, ValuesBeyondTheRangesAreRefused) {
  TempDir t;
  const std::string src = (fs::path(FERI_TEST_VECTORS) / "int32_limits.fap").string();
  const fs::path out = t / "x.fba";
  Result r = run(feri() + " convert " + q(src) + " -o " + q(out.string()));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("largest FBA range"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
