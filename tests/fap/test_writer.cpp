// The writer: canonical output byte for byte, round trips, the Xface and GRETA dialects.
#include <random>

#include "test_util.h"

using namespace feri_test;

namespace {

fap::Stream small_stream() {
  fap::Stream s;
  s.header.version = "2.0";  // the writer always writes 2.1
  s.header.name = "my take";
  s.header.rate = {30000, 1001};
  s.header.rate_text = "29.97";
  s.header.declared = 2;
  fap::Frame a;
  a.number = 5;  // renumbered from 0
  a.set(3, 10);
  a.set(4, -2.5);
  fap::Frame b;
  b.number = 7;
  b.mask.set(0);
  b.viseme = {1, 2, 3, 1};
  b.mask.set(1);
  b.expression = {1, 63, 2, 0, 1, 0};
  b.set(68, 7);
  s.frames = {a, b};
  return s;
}

// A canonical stream: version 2.1, frames numbered from 0, rate_text as the writer writes it.
fap::Stream random_stream(unsigned seed, int frames, bool decimals) {
  std::mt19937 rng(seed);
  fap::Stream s;
  s.header.name = "random " + std::to_string(seed);
  s.header.rate = std::vector<fap::Rational>{{25, 1}, {30000, 1001}, {25, 2}, {10, 1}}[seed % 4];
  s.header.rate_text = fap::format_rate(s.header.rate);
  s.header.declared = frames;
  std::uniform_real_distribution<double> real(-2000, 2000);
  for (int i = 0; i < frames; ++i) {
    fap::Frame f;
    f.number = i;
    for (int n = 1; n <= 68; ++n) {
      if (rng() % 3) continue;
      if (n == 1) {
        f.mask.set(0);
        f.viseme = {int(rng() % 15), int(rng() % 15), int(rng() % 64), int(rng() % 2)};
      } else if (n == 2) {
        f.mask.set(1);
        f.expression = {int(rng() % 7), int(rng() % 64), int(rng() % 7), int(rng() % 64), int(rng() % 2), int(rng() % 2)};
      } else {
        double v = decimals && rng() % 2 ? real(rng) : double(int(rng() % 4001) - 2000);
        if (rng() % 10 == 0) v = std::vector<double>{0.1, 1e-7, -0.0001, 123456.789, 2147483647, -2147483648.0}[rng() % 6];
        if (!fap::fap_info(n).bidirectional) v = std::min(std::fabs(v), 2147483647.0);
        f.set(n, v);
      }
    }
    s.frames.push_back(f);
  }
  return s;
}

}  // namespace

TEST(Writer, CanonicalOutputIsByteExact) {
  std::string expected =
      "2.1 my take 29.97 2\n"
      "0 0 1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n"
      "0 10 -2.5\n"
      "1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 1\n"
      "1 1 2 3 1 1 63 2 0 1 0 7\n";
  EXPECT_EQ(fap::write_string(small_stream()), expected);
}

TEST(Writer, EmptyNameBecomesUntitledAndReadsBackWithoutWarning) {
  fap::Stream s;
  s.header.rate = {25, 1};
  std::string t = fap::write_string(s);
  EXPECT_EQ(t, "2.1 untitled 25 0\n");
  EXPECT_TRUE(parse(t, true).warnings.empty());
}

TEST(Writer, ExactShortestDecimals) {
  fap::Stream s;
  s.header = {"2.1", "d", "25", {25, 1}, 1};
  fap::Frame f;
  f.set(4, 0.1);
  f.set(5, -1e-7);
  f.set(6, 1.0 / 3.0);
  f.set(7, 2147483647);
  f.set(8, -2147483648.0);
  f.set(9, -0.0);
  s.frames = {f};
  auto l = lines_of(fap::write_string(s));
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[2], "0 0.1 -1e-07 0.3333333333333333 2147483647 -2147483648 0");
}

TEST(Writer, CanonicalRoundTrip) {
  for (unsigned seed = 1; seed <= 40; ++seed) {
    fap::Stream s = random_stream(seed, 30, seed % 2 == 0);
    std::string t = fap::write_string(s);
    auto p = parse(t, true);  // canonical output passes strict mode
    EXPECT_EQ(p.stream.header, s.header) << "seed " << seed;
    ASSERT_EQ(p.stream.frames.size(), s.frames.size());
    for (size_t i = 0; i < s.frames.size(); ++i) ASSERT_EQ(p.stream.frames[i], s.frames[i]) << "seed " << seed << " frame " << i;
    // And writing again gives the same bytes.
    EXPECT_EQ(fap::write_string(p.stream), t);
  }
}

TEST(Writer, SmallStreamRoundTripsExceptRenumbering) {
  fap::Stream s = small_stream();
  auto p = parse(fap::write_string(s), true);
  EXPECT_EQ(p.stream.header.version, "2.1");
  EXPECT_EQ(p.stream.header.name, "my take");
  EXPECT_EQ(p.stream.header.rate, (fap::Rational{30000, 1001}));
  ASSERT_EQ(p.stream.frames.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    fap::Frame want = s.frames[i];
    want.number = int64_t(i);
    EXPECT_EQ(p.stream.frames[i], want);
  }
}

TEST(Writer, XfaceDialectKeepsDecimalsAndWritesTheNameAsOneToken) {
  fap::Stream s = small_stream();
  s.frames[0].set(5, 2.5);
  s.frames[0].set(6, -0.4);
  char* mem = nullptr;
  size_t len = 0;
  std::FILE* out = open_memstream(&mem, &len);
  {
    fap::Writer w(out, fap::Dialect::Xface);
    w.header(s.header);
    for (const auto& f : s.frames) w.frame(f);
    w.flush();
    EXPECT_EQ(w.rounded_values(), 0);
    EXPECT_EQ(w.dropped_fap12(), 0);
    EXPECT_TRUE(w.header_name_changed());  // "my take"
  }
  std::fclose(out);
  std::string t(mem, len);
  std::free(mem);
  EXPECT_EQ(t, fap::write_string(s, fap::Dialect::Xface));
  auto l = lines_of(t);
  ASSERT_EQ(l.size(), 5u);
  EXPECT_EQ(l[0], "2.1 my_take 29.97 2");
  EXPECT_EQ(l[2], "0 10 -2.5 2.5 -0.4");
  auto p = parse(t, true);
  ASSERT_EQ(p.stream.frames.size(), 2u);
  EXPECT_EQ(p.stream.frames[0].value(4), -2.5);
  EXPECT_EQ(p.stream.frames[1].viseme, (fap::Viseme{1, 2, 3, 1}));  // Xface keeps FAP 1/2
  EXPECT_EQ(p.stream.frames[1].expression, (fap::Expression{1, 63, 2, 0, 1, 0}));
  std::FILE* scratch = std::tmpfile();
  ASSERT_NE(scratch, nullptr);
  {
    fap::Writer same(scratch, fap::Dialect::Xface);
    s.header.name = "one_token";
    same.header(s.header);
    EXPECT_FALSE(same.header_name_changed());
  }
  std::fclose(scratch);
}

TEST(Writer, GretaDialect69FlagsNoFap12ReadsBackWithW01) {
  fap::Stream s = small_stream();
  std::string t = fap::write_string(s, fap::Dialect::Greta);
  auto l = lines_of(t);
  ASSERT_EQ(l.size(), 5u);
  EXPECT_EQ(l[0], "2.1 my take 29.97 2");
  for (int i : {1, 3}) {
    std::istringstream ss(l[size_t(i)]);
    std::vector<std::string> flags;
    for (std::string w; ss >> w;) flags.push_back(w);
    ASSERT_EQ(flags.size(), 69u);
    EXPECT_EQ(flags[68], "0");
    EXPECT_EQ(flags[0], "0");  // FAP 1 and 2 dropped
    EXPECT_EQ(flags[1], "0");
  }
  EXPECT_EQ(l[2], "0 10 -3");  // -2.5 rounded
  EXPECT_EQ(l[4], "1 7");
  auto p = parse(t);
  ASSERT_EQ(p.stream.frames.size(), 2u);
  ASSERT_EQ(p.warnings.size(), 2u);
  for (const auto& w : p.warnings) EXPECT_EQ(w.code, "W01");
  EXPECT_EQ(p.warnings[0].line, 2);
  EXPECT_EQ(p.warnings[1].line, 4);
  EXPECT_FALSE(p.stream.frames[1].has(1));
  EXPECT_FALSE(p.stream.frames[1].has(2));
  EXPECT_EQ(p.stream.frames[1].value(68), 7);
  EXPECT_EQ(error_of(t, true).code, "W01");
}

TEST(Writer, GretaCountsDroppedFrames) {
  fap::Stream s = small_stream();
  std::FILE* out = std::tmpfile();
  ASSERT_NE(out, nullptr);
  fap::Writer w(out, fap::Dialect::Greta);
  w.header(s.header);
  for (const auto& f : s.frames) w.frame(f);
  w.flush();
  EXPECT_EQ(w.dropped_fap12(), 1);
  EXPECT_EQ(w.rounded_values(), 1);
  std::fclose(out);
}

TEST(Writer, WriteErrorThrows) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "/dev/full is absent";
  std::FILE* out = std::fopen("/dev/full", "w");
  ASSERT_NE(out, nullptr);
  {
    fap::Writer w(out, fap::Dialect::Canonical);
    w.header(small_stream().header);
    w.frame(small_stream().frames[0]);
    EXPECT_THROW(w.flush(), std::runtime_error);
  }
  std::fclose(out);
}

TEST(Writer, LargeStreamSpansSeveralBufferFlushes) {
  fap::Stream s = random_stream(99, 12000, true);  // about 3 MB of text
  TempDir d;
  std::string path = (d / "w.fap").string();
  std::FILE* out = std::fopen(path.c_str(), "wb");
  ASSERT_NE(out, nullptr);
  {
    fap::Writer w(out);
    w.header(s.header);
    for (const auto& f : s.frames) w.frame(f);
    w.flush();
  }
  std::fclose(out);
  std::string t = slurp(path);
  EXPECT_GT(t.size(), size_t(2) << 20);
  EXPECT_EQ(t, fap::write_string(s));
  fap::Stream r = fap::read_stream(path);
  EXPECT_EQ(r.frames, s.frames);
}

TEST(Writer, DialectNames) {
  for (auto d : {fap::Dialect::Canonical, fap::Dialect::Xface, fap::Dialect::Greta})
    EXPECT_EQ(fap::parse_dialect(fap::dialect_name(d)), d);
  EXPECT_THROW(fap::parse_dialect("mpeg"), std::invalid_argument);
  ASSERT_EQ(fap::dialect_table().size(), 3u);
  for (const fap::DialectInfo& d : fap::dialect_table()) {
    EXPECT_EQ(fap::parse_dialect(d.name), d.dialect);
    EXPECT_STREQ(fap::dialect_name(d.dialect), d.name);
  }
  try {
    fap::parse_dialect("mpeg");
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown dialect 'mpeg' (expected canonical, xface or greta)");
  }
}

TEST(Format, GAndExact) {
  EXPECT_EQ(fap::format_g(10), "10");
  EXPECT_EQ(fap::format_g(-2), "-2");
  EXPECT_EQ(fap::format_g(3.5), "3.5");
  EXPECT_EQ(fap::format_g(0.1), "0.1");
  EXPECT_EQ(fap::format_g(1234567), "1.23457e+06");
  EXPECT_EQ(fap::format_g(1e-6), "1e-06");
  EXPECT_EQ(fap::format_exact(0.1), "0.1");
  EXPECT_EQ(fap::format_exact(-2), "-2");
  EXPECT_EQ(fap::format_exact(1234567), "1234567");
  for (double v : {1.0 / 3.0, 0.1 + 0.2, -1e-300, 2147483647.5, 6.02e23}) EXPECT_EQ(std::stod(fap::format_exact(v)), v);
}
