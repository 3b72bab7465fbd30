// The value lines' two paths: a line with at least 64 bytes of the buffer after it is read
// token-parallel when it has the common shape, any other line (or one the fast path turns
// down) by the general path. Both must give the same values, warnings and errors.
#include <random>

#include "test_util.h"

using namespace feri_test;

namespace {

// A one-frame file whose value line is `values` (FAPs 3.. in order, as many as it has
// tokens, at most 66), then, when `padded`, a long comment so that the fast path may run.
std::string one_frame(const std::vector<std::string>& values, bool padded, const std::string& sep = " ") {
  std::vector<char> flags(68, '0');
  for (size_t i = 0; i < values.size(); ++i) flags[i + 2] = '1';
  std::string t = "2.1 v 25 1\n";
  for (size_t i = 0; i < 68; ++i) t += std::string(i ? " " : "") + flags[i];
  t += "\n0";
  for (const std::string& v : values) t += sep + v;
  t += "\n";
  if (padded) t += "# " + std::string(200, 'x') + "\n";
  return t;
}

// What the reader makes of a text: its frames, or its error as text.
std::string outcome(const std::string& text) {
  try {
    Parsed p = parse(text);
    std::string s;
    for (const auto& f : p.stream.frames)
      for (int n = 3; n <= 68; ++n)
        if (f.has(n)) s.append(std::to_string(f.value(n))).append(std::signbit(f.value(n)) ? "(-) " : " ");
    for (const auto& w : p.warnings) s.append("\n").append(w.str(false));
    return s;
  } catch (const fap::ParseError& e) {
    return e.what();
  }
}

void expect_both_paths_agree(const std::vector<std::string>& values, const std::string& sep = " ") {
  EXPECT_EQ(outcome(one_frame(values, true, sep)), outcome(one_frame(values, false, sep)))
      << "values: " << ::testing::PrintToString(values);
}

}  // namespace

TEST(ReaderValues, EveryIntegerLengthAndSignAsTheGeneralPath) {
  for (int digits = 1; digits <= 10; ++digits) {
    std::string nines(size_t(digits), '9'), one(size_t(digits), '0');
    one[0] = '1';
    expect_both_paths_agree({nines, one, "-" + nines, "-" + one, "+" + one, "0" + one});
  }
  // Values in place: the padded line (the fast path's) is read exactly.
  Parsed p = parse(one_frame({"0", "-0", "7", "-12", "00042", "99999999", "-99999999", "-1"}, true));
  const fap::Frame& f = p.stream.frames.at(0);
  const double want[] = {0, 0, 7, -12, 42, 99999999, -99999999, -1};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(f.value(3 + i), want[i]) << i;
  EXPECT_FALSE(std::signbit(f.value(4)));  // "-0" reads as 0, as the general path reads it
  // The int32 limits and beyond (9 digits and more: the general path).
  expect_both_paths_agree({"2147483647", "-2147483648", "123456789", "1"});
}

TEST(ReaderValues, RandomIntegersReadExactly) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> len(1, 8), digit(0, 9), coin(0, 1);
  std::string t = "2.1 r 25 500\n";
  std::vector<std::vector<double>> want;
  for (int fr = 0; fr < 500; ++fr) {
    t += "0 0";
    for (int i = 2; i < 68; ++i) t += " 1";
    t.append("\n").append(std::to_string(fr));
    want.emplace_back();
    for (int i = 2; i < 68; ++i) {
      std::string s = coin(rng) ? "-" : "";
      int64_t v = 0;
      for (int k = len(rng); k > 0; --k) {
        int d = digit(rng);
        s += char('0' + d);
        v = v * 10 + d;
      }
      t += (coin(rng) ? "  " : " ") + s;
      want.back().push_back(s[0] == '-' ? -double(v) : double(v));
    }
    t += "\n";
  }
  Parsed p = parse(t);
  ASSERT_EQ(p.stream.frames.size(), 500u);
  for (size_t fr = 0; fr < 500; ++fr)
    for (int i = 2; i < 68; ++i) ASSERT_EQ(p.stream.frames[fr].v[size_t(i)], want[fr][size_t(i - 2)]) << fr << " " << i;
}

TEST(ReaderValues, DecimalsLimitsAndRefusalsAsTheGeneralPath) {
  const std::vector<std::vector<std::string>> lines = {
      {"0.5", "-3.25", "1e2", "1.5e-3", ".5", "-2.", "1e-400", "12"},
      {"2147483648"}, {"-2147483649"}, {"99999999999"}, {"inf"}, {"-nan"}, {"1e999"},
      {"12a"}, {"1-2"}, {"-"}, {"--5"}, {"5-"}, {"+-5"}, {"4", "5", "6", "7"},
      {"1", "2#", "3"}, {"1", "#", "comment"}, {"\x01"}, {"1", "-5", "-600"},
  };
  for (const auto& l : lines) expect_both_paths_agree(l);
  expect_both_paths_agree({"1", "-2", "3"}, "\t");
  expect_both_paths_agree({"1", "-2", "3"}, " \t ");
  // More values than the mask sets, on a padded line: the general path's message.
  std::string t = one_frame({"1", "2"}, true);
  t.replace(t.find("\n0 1 2\n"), 7, "\n0 1 2 3\n");
  EXPECT_EQ(error_of(t).code, "E14");
}

TEST(ReaderValues, ManyWarningsAreCountedAndTheFirstTenShown) {
  // Every frame: three unidirectional FAPs below 0 (3 open_jaw, 41, 42) and one that is not (4).
  std::string t = "2.1 w 25 1000\n";
  for (int fr = 0; fr < 1000; ++fr) t += mask({3, 4, 41, 42}) + "\n" + std::to_string(fr) + " -1 -2 -3 -4\n";
  fap::ReadOptions o;
  std::vector<fap::Diagnostic> shown;
  o.on_warning = [&](const fap::Diagnostic& d) { shown.push_back(d); };
  fap::Reader r = fap::Reader::from_memory(t, "w.fap", o);
  fap::Frame f;
  while (r.next(f)) {
  }
  EXPECT_EQ(r.warnings(), 3000);
  ASSERT_EQ(shown.size(), 10u);
  EXPECT_EQ(shown[0].line, 3);
  EXPECT_EQ(shown[0].column, 3);
  EXPECT_NE(shown[1].message.find("FAP 41"), std::string::npos) << shown[1].message;
  EXPECT_EQ(shown[3].line, 5);
  EXPECT_NE(shown[9].message.find("further warnings like this are counted, not shown"), std::string::npos);
  EXPECT_EQ(error_of(t, true).code, "W07");
}
