// One bad input per refused case: the code, the message, and file:line:column.
#include <random>

#include "test_util.h"

using namespace feri_test;

namespace {

const std::string H = "2.1 bad 25 1\n";  // line 1
std::string m(std::initializer_list<int> on) { return mask(on) + "\n"; }

struct Case {
  const char* label;
  std::string text;
  const char* code;
  int64_t line, column;
  std::string message;  // exact message
  const char* strict_code = nullptr;  // when strict mode stops earlier, at a deviation
};

std::string flags(int n, int one_at = 0) {
  std::string s;
  for (int i = 1; i <= n; ++i) s += std::string(i > 1 ? " " : "") + (i == one_at ? "1" : "0");
  return s;
}

}  // namespace

TEST(Errors, RefusedInBothModes) {
  const std::vector<Case> cases = {
      // masks
      {"mask flag 2", H + "0 0 2" + " " + flags(65) + "\n0\n", "E05", 2, 5, "mask flag 3: expected 0 or 1, found '2'"},
      {"mask flag letter", H + "0 x" + " " + flags(66) + "\n0\n", "E05", 2, 3, "mask flag 2: expected 0 or 1, found 'x'"},
      {"mask flag 01", H + "01" + " " + flags(67) + "\n0\n", "E05", 2, 1, "mask flag 1: expected 0 or 1, found '01'"},
      {"67 flags", H + flags(67) + "\n0\n", "E06", 2, 134, "mask line has 67 flags, expected 68"},
      {"69th flag is 1", H + flags(69, 69) + "\n0\n", "E07", 2, 137, "mask flag 69 must be 0 (only 68 FAPs exist), found 1"},
      // (strict mode stops at the 69th flag already: W01)
      {"70 flags", H + flags(70) + "\n0\n", "E07", 2, 139, "mask line has more than 69 flags: expected 68", "W01"},
      // values
      {"non-numeric value", H + m({3}) + "0 abc\n", "E08", 3, 3, "FAP 3 (open_jaw): expected a number, found 'abc'"},
      {"number with junk", H + m({3, 4}) + "0 1 2x\n", "E08", 3, 5, "FAP 4 (lower_t_midlip): expected a number, found '2x'"},
      {"decimal frame number", H + m({3}) + "1.5 2\n", "E08", 3, 1, "the frame number: expected a whole number, found '1.5'"},
      {"text frame number", H + m({3}) + "first 2\n", "E08", 3, 1, "the frame number: expected a number, found 'first'"},
      {"decimal viseme field", H + m({1}) + "0 1.5 0 0 0\n", "E08", 3, 3,
       "FAP 1 (viseme) viseme_select1: expected a whole number, found '1.5'"},
      {"inf", H + m({3}) + "0 inf\n", "E10", 3, 3, "FAP 3 (open_jaw): non-finite value 'inf'"},
      {"-inf", H + m({4}) + "0 -inf\n", "E10", 3, 3, "FAP 4 (lower_t_midlip): non-finite value '-inf'"},
      {"+Infinity", H + m({4}) + "0 +Infinity\n", "E10", 3, 3, "FAP 4 (lower_t_midlip): non-finite value '+Infinity'"},
      {"nan", H + m({4}) + "0 nan\n", "E10", 3, 3, "FAP 4 (lower_t_midlip): non-finite value 'nan'"},
      {"NaN in FAP 2", H + m({2}) + "0 NaN 0 0 0 0 0\n", "E10", 3, 3,
       "FAP 2 (expression) expression_select1: non-finite value 'NaN'"},
      {"1e999", H + m({4}) + "0 1e999\n", "E10", 3, 3, "FAP 4 (lower_t_midlip): '1e999' is too large to be finite"},
      {"2147483648", H + m({4}) + "0 2147483648\n", "E11", 3, 3, "FAP 4 (lower_t_midlip): 2147483648 is outside the 32-bit range"},
      {"-2147483649", H + m({4}) + "0 -2147483649\n", "E11", 3, 3, "FAP 4 (lower_t_midlip): -2147483649 is outside the 32-bit range"},
      {"3e9", H + m({4}) + "0 3e9\n", "E11", 3, 3, "FAP 4 (lower_t_midlip): 3e9 is outside the 32-bit range"},
      {"20 digits", H + m({4}) + "0 99999999999999999999\n", "E11", 3, 3,
       "FAP 4 (lower_t_midlip): 99999999999999999999 is outside the 32-bit range"},
      {"frame number 2^31", H + m({4}) + "2147483648 1\n", "E11", 3, 1, "the frame number: 2147483648 is outside the 32-bit range"},
      // truncated frames
      {"EOF after mask", H + m({3}), "E09", 2, 0, "truncated frame: the mask line 2 has no value line"},
      {"EOF after mask and comments", H + m({3}) + "# nothing\n\n", "E09", 2, 0, "truncated frame: the mask line 2 has no value line"},
      {"too few values", H + m({3, 4}) + "0 5\n", "E09", 3, 4,
       "truncated frame: expected FAP 4 (lower_t_midlip), found the end of the line"},
      {"too few viseme fields", H + m({1}) + "0 1 2\n", "E09", 3, 6,
       "truncated frame: expected FAP 1 (viseme) viseme_blend, found the end of the line"},
      // A second mask line where the value line should be: read as frame 0 with FAP 3 = 0.
      {"value line missing", H + m({3}) + m({3}) + "0 1\n", "E14", 3, 5,
       "frame has more values than its mask line sets (1 FAPs): unexpected '1' (this line looks like a mask line: is a value "
       "line missing?)"},
      {"comment eats the values", H + m({3}) + "0 # 5\n", "E09", 3, 3, "truncated frame: expected FAP 3 (open_jaw), found the end of the line"},
      // extra values
      {"extra value", H + m({3}) + "0 5 6\n", "E14", 3, 5, "frame has more values than its mask line sets (1 FAPs): unexpected '6'"},
      {"extra value empty mask", H + m({}) + "0 5\n", "E14", 3, 3, "frame has more values than its mask line sets (0 FAPs): unexpected '5'"},
      // header
      {"empty file", "", "E01", 0, 0, "empty file: expected a header line '<version> <name> <fps> <frames>'"},
      {"only comments", "# a\n\n  \n# b\n", "E01", 0, 0, "empty file: expected a header line '<version> <name> <fps> <frames>'"},
      {"no header", m({3}) + "0 5\n", "E02", 1, 1, "the file has no header line: the first line looks like a mask line"},
      {"header without rate and count", "2.1 name\n", "E02", 1, 9,
       "header needs '<version> <name> <fps> <frames>', found 2 field(s): the frame rate or the frame count is missing"},
      {"header of one field", "2.1\n", "E02", 1, 4,
       "header needs '<version> <name> <fps> <frames>', found 1 field(s): the frame rate or the frame count is missing"},
      {"bad version", "v2 name 25 1\n", "E02", 1, 1, "header: expected a version number such as 2.1, found 'v2'"},
      {"rate 0", "2.1 bad 0 1\n", "E03", 1, 9, "header: the frame rate must be a positive finite number, found '0'"},
      {"rate -5", "2.1 bad -5 1\n", "E03", 1, 9, "header: the frame rate must be a positive finite number, found '-5'"},
      {"rate text", "2.1 bad fast 1\n", "E03", 1, 9, "header: expected the frame rate, found 'fast'"},
      {"rate inf", "2.1 bad inf 1\n", "E03", 1, 9, "header: the frame rate must be a positive finite number, found 'inf'"},
      {"rate with exponent", "2.1 bad 2.5e1 1\n", "E03", 1, 9,
       "header: expected a decimal frame rate such as 25 or 29.97, found '2.5e1'"},
      {"count text", "2.1 bad 25 many\n", "E04", 1, 12, "header: expected the frame count (a whole number >= 0), found 'many'"},
      {"count negative", "2.1 bad 25 -1\n", "E04", 1, 12, "header: expected the frame count (a whole number >= 0), found '-1'"},
      {"count decimal", "2.1 bad 25 2.5\n", "E04", 1, 12, "header: expected the frame count (a whole number >= 0), found '2.5'"},
      // binary garbage
      {"NUL in header", std::string("2.1 b\0d 25 1\n", 13), "E12", 1, 6,
       "binary data in the header line (byte \\x00): this is not a text .fap file"},
      {"ELF header", std::string("\x7f" "ELF\x02\x01\x01\0\0\0", 10), "E12", 1, 1,
       "binary data in the header line (byte \\x7F): this is not a text .fap file"},
      {"NUL in mask", H + std::string("0 \0 0\n", 6), "E05", 2, 3, "mask flag 2: expected 0 or 1, found '\\x00'"},
  };
  for (const Case& c : cases) {
    for (bool strict : {false, true}) {
      SCOPED_TRACE(std::string(c.label) + (strict ? " (strict)" : " (lenient)"));
      fap::Diagnostic d = error_of(c.text, strict);
      if (strict && c.strict_code) {
        EXPECT_EQ(d.code, c.strict_code);
        continue;
      }
      EXPECT_EQ(d.code, c.code);
      EXPECT_EQ(d.file, "bad.fap");
      EXPECT_EQ(d.line, c.line);
      EXPECT_EQ(d.column, c.column);
      EXPECT_EQ(d.message, c.message);
      std::ostringstream want;
      want << "bad.fap";
      if (c.line) want << ':' << c.line;
      if (c.line && c.column) want << ':' << c.column;
      want << ": error: " << c.message << " [" << c.code << "]";
      EXPECT_EQ(d.str(true), want.str());
    }
  }
}

// A header of three fields is read as '<version> <fps> <frames>' (no name, W05); a
// missing count therefore shows as a bad rate.
TEST(Errors, HeaderWithNameButNoCount) {
  fap::Diagnostic d = error_of("2.1 myname 25\n");
  EXPECT_EQ(d.code, "E02");
  EXPECT_EQ(d.message,
            "header needs '<version> <name> <fps> <frames>': found 3 fields, so the frame rate or the frame count is missing");
  EXPECT_EQ(d.column, 14);
}

// Random bytes: never a crash; refused in strict mode (lenient mode may, very rarely, see
// only comments and blanks after the header, which is valid with a W02 warning).
TEST(Errors, RandomBytesAreRefusedWithoutCrashing) {
  int refused_lenient = 0;
  for (unsigned seed = 1; seed <= 100; ++seed) {
    std::mt19937 rng(seed);
    std::string t(100 + rng() % 3000, '\0');
    for (char& c : t) c = char(rng() & 0xff);
    if (seed > 50) t.replace(0, 11, "2.1 x 25 1\n");  // a valid header, then garbage
    try {
      parse(t);
    } catch (const fap::ParseError& e) {
      ++refused_lenient;
      EXPECT_EQ(e.diagnostic().code[0], 'E') << e.what();
      EXPECT_EQ(e.diagnostic().file, "mem.fap");
      if (seed > 50) {
        EXPECT_GE(e.diagnostic().line, 2) << e.what();
      }
    }
    try {
      parse(t, true);
      ADD_FAILURE() << "random bytes accepted in strict mode (seed " << seed << ")";
    } catch (const fap::ParseError& e) {
      EXPECT_FALSE(e.diagnostic().message.empty());
    }
  }
  EXPECT_GE(refused_lenient, 90);
}

TEST(Errors, DeviationsAreErrorsInStrictMode) {
  struct Dev {
    const char* code;
    std::string text;
  };
  for (const Dev& c : std::vector<Dev>{
           {"W01", H + flags(69) + "\n0\n"},
           {"W02", "2.1 bad 25 2\n" + m({3}) + "0 1\n"},
           {"W03", "2.1 bad 25 2\n" + m({3}) + "3 1\n" + m({3}) + "2 1\n"},
           {"W04", "1.0 bad 25 0\n"},
           {"W05", "2.1 25 0\n"},
           {"W06", H + m({1}) + "0 0 0 99 0\n"},
           {"W07", H + m({41}) + "0 -1\n"},
           {"W08", "\xEF\xBB\xBF" "2.1 bad 25 0\n"},
       }) {
    SCOPED_TRACE(c.code);
    auto p = parse(c.text);
    ASSERT_EQ(p.warnings.size(), 1u);
    EXPECT_EQ(p.warnings[0].code, c.code);
    fap::Diagnostic d = error_of(c.text, true);
    EXPECT_EQ(d.code, c.code);
    EXPECT_EQ(d.message, p.warnings[0].message + " (strict mode)");
    EXPECT_EQ(d.line, p.warnings[0].line);
  }
}

// A line longer than 16 MiB is not text: refused (E13) before the buffer grows further.
TEST(Errors, LineLongerThan16MiB) {
  TempDir d;
  std::string path = (d / "long.fap").string();
  {
    std::string t = "2.1 long 25 1\n# " + std::string((16u << 20) + 1024, 'x') + "\n";
    spit(path, t);
  }
  try {
    fap::read_stream(path);
    ADD_FAILURE() << "no error";
  } catch (const fap::ParseError& e) {
    EXPECT_EQ(e.diagnostic().code, "E13") << e.what();
    EXPECT_EQ(e.diagnostic().line, 2) << e.what();
  }
}
