// The reader: every dialect feature real tools write, streaming, lenient and strict.
#include <algorithm>
#include <random>

#include "test_util.h"

using namespace feri_test;

namespace {

// Three frames: FAP 3 and 4, then FAP 3 only, then FAP 68; numbered 0, 1, 2. `eol` ends lines.
std::string basic(const std::string& eol = "\n", const std::string& sep = " ") {
  auto m = [&](std::initializer_list<int> on) { return mask(on, 68, sep.c_str()); };
  return "2.1" + sep + "basic" + sep + "25" + sep + "3" + eol + m({3, 4}) + eol + "0" + sep + "10" + sep + "-20" + eol +
         m({3}) + eol + "1" + sep + "15" + eol + m({68}) + eol + "2" + sep + "7" + eol;
}

void expect_basic_frames(const fap::Stream& s) {
  ASSERT_EQ(s.frames.size(), 3u);
  const auto& f = s.frames;
  EXPECT_EQ(f[0].number, 0);
  EXPECT_EQ(f[0].mask.count(), 2u);
  EXPECT_TRUE(f[0].has(3));
  EXPECT_TRUE(f[0].has(4));
  EXPECT_EQ(f[0].value(3), 10);
  EXPECT_EQ(f[0].value(4), -20);
  EXPECT_EQ(f[1].number, 1);
  EXPECT_EQ(f[1].mask.count(), 1u);
  EXPECT_EQ(f[1].value(3), 15);
  EXPECT_EQ(f[1].value(4), 0);  // not transmitted: raw value 0, the mask says so
  EXPECT_EQ(f[2].number, 2);
  EXPECT_TRUE(f[2].has(68));
  EXPECT_EQ(f[2].value(68), 7);
}

}  // namespace

TEST(Reader, BasicLf) {
  auto p = parse(basic());
  const fap::Header& h = p.stream.header;
  EXPECT_EQ(h.version, "2.1");
  EXPECT_EQ(h.name, "basic");
  EXPECT_EQ(h.rate_text, "25");
  EXPECT_EQ(h.rate, (fap::Rational{25, 1}));
  EXPECT_EQ(h.declared, 3);
  expect_basic_frames(p.stream);
  EXPECT_TRUE(p.warnings.empty());
}

TEST(Reader, LineEndsLfCrlfCrAndMixedGiveTheSameStream) {
  fap::Stream lf = parse(basic("\n")).stream;
  for (const char* eol : {"\r\n", "\r"}) {
    auto p = parse(basic(eol));
    EXPECT_EQ(p.stream.header, lf.header) << "eol " << (eol[1] ? "CRLF" : "CR");
    EXPECT_EQ(p.stream.frames, lf.frames);
    EXPECT_TRUE(p.warnings.empty());
  }
  // Mixed line ends, and no end on the last line.
  std::string mixed = "2.1 basic 25 3\r\n" + mask({3, 4}) + "\r0 10 -20\n" + mask({3}) + "\r\n1 15\r" + mask({68}) + "\n2 7";
  auto p = parse(mixed);
  EXPECT_EQ(p.stream.frames, lf.frames);
  EXPECT_TRUE(p.warnings.empty());
}

TEST(Reader, TabsAndMixedBlanks) {
  fap::Stream ref = parse(basic()).stream;
  EXPECT_EQ(parse(basic("\n", "\t")).stream.frames, ref.frames);
  EXPECT_EQ(parse(basic("\r\n", " \t ")).stream.frames, ref.frames);
  // Leading and trailing blanks on every line.
  std::string t = "  2.1 basic 25 3 \t\n\t" + mask({3, 4}) + " \n  0   10\t\t-20   \n" + mask({3}) + "\t\n 1 15\n" + mask({68}) +
                  "\n2 7 \n";
  EXPECT_EQ(parse(t).stream.frames, ref.frames);
}

TEST(Reader, CommentsAndBlankLines) {
  fap::Stream ref = parse(basic()).stream;
  std::string t = "# written by hand\n\n   \n# another comment\n2.1 basic 25 3 # trailing header comment\n"
                  "\n# before a mask\n" + mask({3, 4}) + " # after the flags\n\t\n# between mask and values\n0 10 -20 # after values\n" +
                  mask({3}) + "\n   # indented comment\n1 15#no blank before the hash\n\n" + mask({68}) + "\n2 7\n# end\n\n";
  auto p = parse(t);
  EXPECT_EQ(p.stream.header.name, "basic");
  EXPECT_EQ(p.stream.header.declared, 3);
  EXPECT_EQ(p.stream.frames, ref.frames);
  EXPECT_TRUE(p.warnings.empty());
}

TEST(Reader, HeaderNamesWithSpacesBackslashesHashAndUtf8) {
  struct Case {
    std::string header, name;
  };
  for (const Case& c : std::vector<Case>{
           {"2.1 AU Interpolation_1111.fap 25 1", "AU Interpolation_1111.fap"},
           {"2.1 C:\\Users\\x\\FACE\\TempFile 25 1", "C:\\Users\\x\\FACE\\TempFile"},
           {"2.1 two  spaces\tand tab 25 1", "two  spaces\tand tab"},
           {"2.1 take#2 25 1", "take#2"},
           {"2.1 caf\xC3\xA9 25 1", "caf\xC3\xA9"},
           {"2.1 12 25 1", "12"},
       }) {
    auto p = parse(c.header + "\n" + mask({3}) + "\n0 5\n");
    EXPECT_EQ(p.stream.header.name, c.name) << c.header;
    EXPECT_EQ(p.stream.header.rate, (fap::Rational{25, 1}));
    EXPECT_EQ(p.stream.header.declared, 1);
    EXPECT_EQ(p.stream.frames.size(), 1u);
    EXPECT_TRUE(p.warnings.empty()) << c.header;
  }
}

TEST(Reader, HeaderVersionRateAndCount) {
  auto p = parse("2.0 old 29.97 0\n");
  EXPECT_EQ(p.stream.header.version, "2.0");
  EXPECT_EQ(p.stream.header.rate_text, "29.97");
  EXPECT_EQ(p.stream.header.rate, (fap::Rational{30000, 1001}));
  EXPECT_EQ(p.stream.header.declared, 0);
  EXPECT_TRUE(p.stream.frames.empty());
  EXPECT_TRUE(p.warnings.empty());
  EXPECT_EQ(parse("2.1 x 12.5 0\n").stream.header.rate, (fap::Rational{25, 2}));
  EXPECT_EQ(parse("2.1 x 23.976 0\n").stream.header.rate, (fap::Rational{24000, 1001}));
  EXPECT_EQ(parse("2.1 x 10 0\n").stream.header.rate, (fap::Rational{10, 1}));
}

TEST(Reader, HeaderWithoutNameIsAWarning) {
  auto p = parse("2.1 25 1\n" + mask({3}) + "\n0 1\n");
  EXPECT_EQ(p.stream.header.name, "");
  EXPECT_EQ(p.stream.header.rate, (fap::Rational{25, 1}));
  EXPECT_EQ(p.stream.header.declared, 1);
  ASSERT_EQ(p.warnings.size(), 1u);
  EXPECT_EQ(p.warnings[0].code, "W05");
  EXPECT_EQ(p.warnings[0].line, 1);
  auto d = error_of("2.1 25 1\n" + mask({3}) + "\n0 1\n", true);
  EXPECT_EQ(d.code, "W05");
}

TEST(Reader, UnusualVersionIsAWarning) {
  auto p = parse("3.0 x 25 0\n");
  ASSERT_EQ(p.warnings.size(), 1u);
  EXPECT_EQ(p.warnings[0].code, "W04");
  EXPECT_NE(p.warnings[0].message.find("'3.0'"), std::string::npos) << p.warnings[0].message;
  EXPECT_EQ(p.stream.header.version, "3.0");
  EXPECT_EQ(error_of("3.0 x 25 0\n", true).code, "W04");
}

TEST(Reader, Utf8BomIsAWarning) {
  std::string t = "\xEF\xBB\xBF" "2.1 bom 25 1\n" + mask({3}) + "\n0 4\n";
  auto p = parse(t);
  EXPECT_EQ(p.stream.header.version, "2.1");
  EXPECT_EQ(p.stream.header.name, "bom");
  ASSERT_EQ(p.stream.frames.size(), 1u);
  ASSERT_EQ(p.warnings.size(), 1u);
  EXPECT_EQ(p.warnings[0].code, "W08");
  EXPECT_EQ(error_of(t, true).code, "W08");
}

TEST(Reader, Mask69FlagsIsAWarningWithFileAndLine) {
  std::string t = "2.1 AU Interpolation 25 2\n" + mask({19, 20}, 69) + "\n0 1 2\n" + mask({3}, 69) + " \n1 5\n";
  auto p = parse(t, false, "greta.fap");
  ASSERT_EQ(p.stream.frames.size(), 2u);
  EXPECT_EQ(p.stream.frames[0].mask.count(), 2u);
  EXPECT_EQ(p.stream.frames[0].value(19), 1);
  EXPECT_EQ(p.stream.frames[0].value(20), 2);
  EXPECT_EQ(p.stream.frames[1].value(3), 5);
  ASSERT_EQ(p.warnings.size(), 2u);
  for (const auto& w : p.warnings) {
    EXPECT_EQ(w.code, "W01");
    EXPECT_EQ(w.file, "greta.fap");
  }
  EXPECT_EQ(p.warnings[0].line, 2);
  EXPECT_EQ(p.warnings[0].column, 137);  // the 69th flag
  EXPECT_EQ(p.warnings[1].line, 4);
  std::string s = p.warnings[0].str(false);
  EXPECT_EQ(s.rfind("greta.fap:2:137: warning: ", 0), 0u) << s;
  EXPECT_NE(s.find("[W01]"), std::string::npos) << s;
  auto d = error_of(t, true, "greta.fap");
  EXPECT_EQ(d.code, "W01");
  EXPECT_EQ(d.line, 2);
  EXPECT_NE(d.message.find("strict mode"), std::string::npos) << d.message;
}

TEST(Reader, WarningsAreCountedButShownAtMostTenTimesPerCode) {
  std::string t = "2.1 many 25 15\n";
  for (int i = 0; i < 15; ++i) t += mask({3}, 69) + "\n" + std::to_string(i) + " 1\n";
  fap::ReadOptions o;
  std::vector<fap::Diagnostic> shown;
  o.on_warning = [&](const fap::Diagnostic& d) { shown.push_back(d); };
  fap::Reader r = fap::Reader::from_memory(t, "many.fap", o);
  fap::Frame f;
  while (r.next(f)) {
  }
  EXPECT_EQ(r.frames_read(), 15);
  EXPECT_EQ(r.warnings(), 15);
  ASSERT_EQ(shown.size(), 10u);
  EXPECT_NE(shown.back().message.find("further warnings"), std::string::npos) << shown.back().message;
}

TEST(Reader, FrameNumbersFrom0From1OrAnywhere) {
  for (int64_t start : {0, 1, 1000, 2147483000}) {
    std::string t = "2.1 n 25 3\n";
    for (int i = 0; i < 3; ++i) t += mask({3}) + "\n" + std::to_string(start + 2 * i) + " " + std::to_string(i) + "\n";
    auto p = parse(t);
    ASSERT_EQ(p.stream.frames.size(), 3u);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(p.stream.frames[size_t(i)].number, start + 2 * i);
    EXPECT_TRUE(p.warnings.empty()) << start;
  }
}

TEST(Reader, FrameNumberThatDoesNotIncreaseIsAWarning) {
  std::string t = "2.1 n 25 3\n" + mask({3}) + "\n5 1\n" + mask({3}) + "\n5 2\n" + mask({3}) + "\n4 3\n";
  auto p = parse(t);
  ASSERT_EQ(p.stream.frames.size(), 3u);
  ASSERT_EQ(p.warnings.size(), 2u);
  EXPECT_EQ(p.warnings[0].code, "W03");
  EXPECT_EQ(p.warnings[0].line, 5);
  EXPECT_EQ(p.warnings[1].line, 7);
  EXPECT_EQ(error_of(t, true).code, "W03");
}

TEST(Reader, IntegerAndDecimalValues) {
  std::string t = "2.1 d 25 1\n" + mask({3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15}) +
                  "\n0 0.5 -3.25 +7 007 1e2 -0 2147483647 -2147483648 1.5e-3 -0.125 .5 -2.\n";
  auto p = parse(t);
  ASSERT_EQ(p.stream.frames.size(), 1u);
  const auto& f = p.stream.frames[0];
  EXPECT_EQ(f.value(3), 0.5);
  EXPECT_EQ(f.value(4), -3.25);
  EXPECT_EQ(f.value(5), 7);
  EXPECT_EQ(f.value(6), 7);
  EXPECT_EQ(f.value(7), 100);
  EXPECT_EQ(f.value(8), 0);
  EXPECT_EQ(f.value(9), 2147483647.0);
  EXPECT_EQ(f.value(10), -2147483648.0);
  EXPECT_EQ(f.value(11), 0.0015);
  EXPECT_EQ(f.value(12), -0.125);
  EXPECT_EQ(f.value(13), 0.5);
  EXPECT_EQ(f.value(15), -2);
  EXPECT_TRUE(p.warnings.empty());
}

TEST(Reader, VisemeWithFourFieldsAndExpressionWithSix) {
  std::string t = "2.1 ve 25 3\n" + mask({1, 3}) + "\n0 1 10 32 1 100\n" + mask({2, 68}) + "\n1 6 63 1 20 1 0 -4\n" +
                  mask({1, 2, 3, 68}) + "\n2 14 0 63 0  3 1 0 0 0 1  9 8\n";
  auto p = parse(t);
  ASSERT_EQ(p.stream.frames.size(), 3u);
  const auto& f = p.stream.frames;
  EXPECT_EQ(f[0].viseme, (fap::Viseme{1, 10, 32, 1}));
  EXPECT_EQ(f[0].value(3), 100);
  EXPECT_FALSE(f[0].has(2));
  EXPECT_EQ(f[1].expression, (fap::Expression{6, 63, 1, 20, 1, 0}));
  EXPECT_EQ(f[1].value(68), -4);
  EXPECT_FALSE(f[1].has(1));
  EXPECT_EQ(f[1].viseme, fap::Viseme{});
  EXPECT_EQ(f[2].viseme, (fap::Viseme{14, 0, 63, 0}));
  EXPECT_EQ(f[2].expression, (fap::Expression{3, 1, 0, 0, 0, 1}));
  EXPECT_EQ(f[2].value(3), 9);
  EXPECT_EQ(f[2].value(68), 8);
  EXPECT_TRUE(p.warnings.empty());
}

TEST(Reader, VisemeFieldOutOfRangeIsAWarning) {
  for (const char* values : {"0 15 0 0 0", "0 0 0 64 0", "0 0 0 0 2", "0 -1 0 0 0"}) {
    std::string t = "2.1 v 25 1\n" + mask({1}) + "\n" + values + "\n";
    auto p = parse(t);
    ASSERT_EQ(p.warnings.size(), 1u) << values;
    EXPECT_EQ(p.warnings[0].code, "W06");
    EXPECT_EQ(error_of(t, true).code, "W06");
  }
  std::string t = "2.1 e 25 1\n" + mask({2}) + "\n0 7 0 0 0 0 0\n";
  ASSERT_EQ(parse(t).warnings.size(), 1u);
  EXPECT_NE(parse(t).warnings[0].message.find("expression_select1"), std::string::npos);
}

TEST(Reader, NegativeUnidirectionalFapIsAWarning) {
  std::string t = "2.1 u 25 1\n" + mask({3, 4}) + "\n0 -5 -5\n";  // open_jaw is unidirectional, 4 is not
  auto p = parse(t);
  ASSERT_EQ(p.warnings.size(), 1u);
  EXPECT_EQ(p.warnings[0].code, "W07");
  EXPECT_NE(p.warnings[0].message.find("open_jaw"), std::string::npos) << p.warnings[0].message;
  EXPECT_EQ(p.warnings[0].column, 3);  // at the value, not the frame number
  EXPECT_EQ(p.stream.frames[0].value(3), -5);  // kept as written
  // Past FAP 1's and 2's fields and the FAPs before it.
  const std::string u = "2.1 u 25 1\n" + mask({1, 2, 3, 41}) + "\n12 0 0 0 0  1 2 0 0 0 0  4 -7\n";
  const auto q = parse(u);
  ASSERT_EQ(q.warnings.size(), 1u);
  EXPECT_EQ(q.warnings[0].column, 28);
  EXPECT_EQ(error_of(t, true).code, "W07");
}

TEST(Reader, EmptyMaskFrame) {
  auto p = parse("2.1 e 25 1\n" + mask({}) + "\n0\n");
  ASSERT_EQ(p.stream.frames.size(), 1u);
  EXPECT_TRUE(p.stream.frames[0].mask.none());
}

TEST(Reader, CountMismatchLenientWarnsStrictFails) {
  std::string t = "2.1 c 25 5\n" + mask({3}) + "\n0 1\n";
  auto p = parse(t);
  EXPECT_EQ(p.stream.frames.size(), 1u);
  ASSERT_EQ(p.warnings.size(), 1u);
  EXPECT_EQ(p.warnings[0].code, "W02");
  EXPECT_EQ(p.warnings[0].line, 1);
  auto d = error_of(t, true);
  EXPECT_EQ(d.code, "W02");
  EXPECT_EQ(d.str(true), "bad.fap:1: error: header declares 5 frames, the file has 1 (strict mode) [W02]");
  EXPECT_TRUE(parse(basic(), true).warnings.empty());  // a clean file passes strict mode
}

TEST(Reader, StreamingApi) {
  std::string t = basic();
  fap::Reader r = fap::Reader::from_memory(t, "s.fap");
  EXPECT_EQ(r.header().name, "basic");  // known before the first frame
  EXPECT_EQ(r.file(), "s.fap");
  EXPECT_EQ(r.frames_read(), 0);
  fap::Frame f;
  f.set(50, 9);  // stale content must be cleared by next()
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(r.frames_read(), 1);
  EXPECT_FALSE(f.has(50));
  EXPECT_EQ(f.value(50), 0);
  ASSERT_TRUE(r.next(f));
  ASSERT_TRUE(r.next(f));
  EXPECT_FALSE(r.next(f));
  EXPECT_FALSE(r.next(f));  // stays at the end
  EXPECT_EQ(r.frames_read(), 3);
  EXPECT_EQ(r.warnings(), 0);
}

TEST(Reader, FileAndMemoryGiveTheSameStream) {
  TempDir d;
  for (const std::string& t : {basic(), basic("\r\n", "\t"), basic("\r")}) {
    spit(d / "a.fap", t);
    fap::Stream a = fap::read_stream((d / "a.fap").string());
    fap::Stream b = parse(t).stream;
    EXPECT_EQ(a.header, b.header);
    EXPECT_EQ(a.frames, b.frames);
  }
}

TEST(Reader, WarningNamesTheFilePath) {
  TempDir d;
  std::string path = (d / "with space.fap").string();
  spit(path, "2.1 c 25 2\n" + mask({3}) + "\n0 1\n");
  fap::ReadOptions o;
  std::vector<fap::Diagnostic> w;
  o.on_warning = [&](const fap::Diagnostic& x) { w.push_back(x); };
  fap::read_stream(path, o);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].file, path);
  EXPECT_EQ(w[0].str(false), path + ":1: warning: header declares 2 frames, the file has 1 [W02]");
}

TEST(Reader, OpenMissingFileOrFolderIsE00) {
  TempDir d;
  for (std::string p : {(d / "missing.fap").string(), d.path().string()}) {
    try {
      fap::Reader::open(p);
      ADD_FAILURE() << "no error for " << p;
    } catch (const fap::ParseError& e) {
      EXPECT_EQ(e.diagnostic().code, "E00") << p;
      EXPECT_EQ(e.diagnostic().file, p);
      EXPECT_EQ(std::string(e.what()).rfind(p + ": error: ", 0), 0u) << e.what();
    }
  }
}

// The header's count is never pre-allocated: 2 frames under a header declaring 2e9.
TEST(Reader, DoesNotPreallocateTheDeclaredCount) {
  std::string t = "2.1 huge 25 2000000000\n" + mask({3}) + "\n0 1\n" + mask({3}) + "\n1 2\n";
  TempDir d;
  spit(d / "huge.fap", t);
  for (int from_file = 0; from_file < 2; ++from_file) {
    fap::ReadOptions o;
    std::vector<fap::Diagnostic> w;
    o.on_warning = [&](const fap::Diagnostic& x) { w.push_back(x); };
    fap::Stream s = from_file ? fap::read_stream((d / "huge.fap").string(), o) : fap::read_stream_from_memory(t, "huge.fap", o);
    EXPECT_EQ(s.header.declared, 2000000000);
    ASSERT_EQ(s.frames.size(), 2u);
    EXPECT_EQ(s.frames[1].value(3), 2);
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].code, "W02");
  }
}

namespace {

// A file of frames with `eol` line ends after a padding comment of `pad` bytes (which
// shifts every later byte), with `insert` placed after frame `insert_after`; and the
// frames it holds. The frames do not depend on the padding.
struct Big {
  std::string text;
  std::vector<fap::Frame> frames;
};
Big big_file(size_t min_size, size_t pad, const std::string& eol, const std::string& insert = "", int64_t insert_after = -1) {
  Big b;
  std::mt19937 rng(12345);
  int64_t n = 0;
  std::string frames_text;
  while (frames_text.size() < min_size) {
    fap::Frame f;
    f.number = n;
    std::string vals = std::to_string(n);
    for (int fap : {3, 4, 19, 48, 68}) {
      if (rng() % 3 == 0) continue;
      int v = int(rng() % 2001) - 1000;
      if (fap == 3) v = std::abs(v);
      f.set(fap, v);
      vals += " " + std::to_string(v);
    }
    std::string m;
    for (int i = 1; i <= 68; ++i) m += std::string(i > 1 ? " " : "") + (f.has(i) ? "1" : "0");
    frames_text += m + eol + vals + eol;
    if (n == insert_after) frames_text += insert;
    b.frames.push_back(f);
    ++n;
  }
  b.text = "# " + std::string(pad, 'p') + eol + "2.1 big 25 " + std::to_string(n) + eol + frames_text;
  return b;
}

void expect_reads(const std::string& path, const Big& b, const std::string& what) {
  fap::ReadOptions o;
  int64_t warnings = 0;
  o.on_warning = [&](const fap::Diagnostic&) { ++warnings; };
  fap::Reader r = fap::Reader::open(path, o);
  fap::Frame f;
  size_t i = 0;
  while (r.next(f)) {
    ASSERT_LT(i, b.frames.size()) << what;
    ASSERT_EQ(f, b.frames[i]) << what << ": frame " << i;
    ++i;
  }
  EXPECT_EQ(i, b.frames.size()) << what;
  EXPECT_EQ(warnings, 0) << what;
}

constexpr size_t kMiB = 1 << 20;

}  // namespace

// Files larger than the 1 MiB read buffer, with every kind of byte of a frame landing on
// the first buffer boundary: a CRLF split across it, a CR-only line end as the buffer's
// last byte, numbers and mask lines cut in half.
TEST(Reader, LargeFileLinesStraddleTheBufferBoundary) {
  TempDir d;
  std::string path = (d / "big.fap").string();
  for (const std::string eol : {"\r\n", "\r", "\n"}) {
    Big probe = big_file(kMiB + 4096, 0, eol);
    // The padding that puts the first byte of a value line's end at byte kMiB - 1: with
    // pad p, byte i of the probe moves to i + p.
    size_t end_pad = 0;
    for (size_t pad = 0; pad < 400; ++pad) {
      size_t i = kMiB - 1 - pad;
      if (probe.text[i] == eol[0] && std::isdigit(static_cast<unsigned char>(probe.text[i - 1])) &&
          probe.text.compare(i + eol.size(), 2, "0 ") == 0) {
        end_pad = pad;
        break;
      }
    }
    ASSERT_GT(end_pad, 0u);
    std::vector<size_t> pads;
    for (size_t p = end_pad - 2; p <= end_pad + 2; ++p) pads.push_back(p);
    for (size_t p = end_pad > 150 ? end_pad - 150 : 0; p < end_pad + 150; p += 5) pads.push_back(p);
    for (size_t pad : pads) {
      Big b = big_file(kMiB + 4096, pad, eol);
      spit(path, b.text);
      std::string what = "eol " + std::string(eol == "\r\n" ? "CRLF" : eol == "\r" ? "CR" : "LF") + " pad " + std::to_string(pad) +
                         " bytes at the boundary " + std::to_string(int(b.text[kMiB - 1])) + "," + std::to_string(int(b.text[kMiB]));
      if (pad == end_pad && eol == "\r\n") {
        ASSERT_EQ(b.text[kMiB - 1], '\r') << what;
        ASSERT_EQ(b.text[kMiB], '\n') << what;
      }
      if (pad == end_pad && eol == "\r") {
        ASSERT_EQ(b.text[kMiB - 1], '\r') << what;
        ASSERT_EQ(b.text[kMiB], '0') << what;
      }
      expect_reads(path, b, what);
      if (HasFatalFailure()) return;
    }
  }
}

// Several refills, and a 3 MiB comment line: longer than the read buffer, so the buffer
// must grow (but below the 16 MiB limit).
TEST(Reader, MultiMegabyteFileAndLongCommentLine) {
  TempDir d;
  std::string path = (d / "big.fap").string();
  for (const std::string eol : {"\r\n", "\n"}) {
    Big b = big_file(5 * kMiB, 3, eol, "# " + std::string(3 * kMiB, 'c') + eol, 9000);
    ASSERT_GT(b.frames.size(), 9000u);
    spit(path, b.text);
    expect_reads(path, b, "5 MiB with a 3 MiB comment");
    // The same through memory.
    auto p = parse(b.text);
    EXPECT_EQ(p.stream.frames, b.frames);
  }
}
