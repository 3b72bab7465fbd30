// The xface and greta dialects load in their tools' readers: every shared conformance file
// and every own vector is written in each dialect and read back by a small reader that
// follows spec/fap-format.md ("How the Xface and GRETA readers read"), not by fap::Reader.
#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <optional>

#include "tests/fap/test_util.h"

using namespace feri_test;

namespace {

struct ToolFrame {
  int64_t number = 0;
  std::vector<bool> flags;              // as the tool's mask line set them
  std::vector<std::string> tokens;      // the value tokens, in order, after the frame number
};

struct ToolFile {
  std::string name;   // the header name as the tool takes it (Xface only)
  int64_t rate = 0;   // the rate as the tool takes it (Xface only)
  int64_t count = 0;  // the declared count (Xface only)
  std::vector<ToolFrame> frames;
};

bool whole_token(const std::string& t, bool allow_sign = true) {
  size_t i = allow_sign && !t.empty() && (t[0] == '-' || t[0] == '+') ? 1 : 0;
  if (i == t.size()) return false;
  for (; i < t.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(t[i]))) return false;
  return true;
}

// Java's Integer.parseInt: an optional sign and digits, within 32 bits.
std::optional<int64_t> java_int(const std::string& t) {
  if (!whole_token(t) || t.size() > 12) return std::nullopt;
  int64_t v = std::stoll(t);
  if (v < INT32_MIN || v > INT32_MAX) return std::nullopt;
  return v;
}

// Xface: whitespace tokens over the whole input; header version, one-token name (< 255
// bytes), rate truncated, count; then 68 flags, the frame number as an index below the
// count, and per transmitted FAP 4 / 6 / 1 tokens.
std::optional<ToolFile> read_like_xface(const std::string& text, std::string& why) {
  std::istringstream in(text);
  ToolFile f;
  std::string version, rate, count;
  if (!(in >> version >> f.name >> rate >> count)) return why = "header", std::nullopt;
  if (f.name.size() >= 255) return why = "name overflows the 255-byte buffer", std::nullopt;
  char* end = nullptr;
  std::strtod(version.c_str(), &end);
  if (*end) return why = "version " + version, std::nullopt;
  float fps = std::strtof(rate.c_str(), &end);
  if (*end || !(fps > 0)) return why = "rate " + rate, std::nullopt;
  f.rate = int64_t(short(fps));
  if (!whole_token(count, false)) return why = "count " + count, std::nullopt;
  f.count = std::stoll(count);
  for (std::string t; in >> t;) {
    ToolFrame fr;
    for (int i = 0; i < 68; ++i) {
      if (i && !(in >> t)) return why = "truncated mask", std::nullopt;
      if (!whole_token(t)) return why = "mask token " + t, std::nullopt;
      fr.flags.push_back(std::stoi(t) != 0);
    }
    if (!(in >> t) || !whole_token(t)) return why = "frame number", std::nullopt;
    fr.number = std::stoll(t);
    if (fr.number < 0 || fr.number >= f.count) return why = "frame number " + t + " outside the count", std::nullopt;
    for (int i = 0; i < 68; ++i) {
      if (!fr.flags[size_t(i)]) continue;
      for (int k = 0; k < (i == 0 ? 4 : i == 1 ? 6 : 1); ++k) {
        if (!(in >> t)) return why = "truncated values", std::nullopt;
        fr.tokens.push_back(t);
      }
    }
    f.frames.push_back(fr);
  }
  return f;
}

// GRETA: lines; the first ignored; then mask line / value line pairs, each line tokenized,
// every token an Integer.parseInt.
std::optional<ToolFile> read_like_greta(const std::string& text, std::string& why) {
  std::vector<std::string> lines;
  std::string cur;
  for (size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (c == '\n' || c == '\r') {
      lines.push_back(cur);
      cur.clear();
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) lines.push_back(cur);
  if (lines.empty()) return why = "no header line", std::nullopt;
  ToolFile f;
  for (size_t l = 1; l < lines.size(); l += 2) {
    if (l + 1 >= lines.size()) return why = "mask line without a value line", std::nullopt;
    std::istringstream masks(lines[l]), values(lines[l + 1]);
    ToolFrame fr;
    std::string t;
    if (!(values >> t) || !java_int(t)) return why = "frame number on line " + std::to_string(l + 2), std::nullopt;
    fr.number = *java_int(t);
    while (masks >> t) {
      auto flag = java_int(t);
      if (!flag) return why = "mask token " + t, std::nullopt;
      fr.flags.push_back(*flag == 1);
      if (*flag != 1) continue;
      if (!(values >> t) || !java_int(t)) return why = "value '" + t + "' on line " + std::to_string(l + 2), std::nullopt;
      fr.tokens.push_back(t);
    }
    f.frames.push_back(fr);
  }
  return f;
}

std::vector<fs::path> dialect_inputs() {
  std::vector<fs::path> files;
  for (fs::path dir : {fs::path(FERI_SHARED_DIR) / "conformance" / "fap", fs::path(FERI_TEST_VECTORS)}) {
    if (!fs::is_directory(dir)) continue;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".fap") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

void skip_note_when_shared_is_absent() {
  fs::path shared = fs::path(FERI_SHARED_DIR) / "conformance" / "fap";
  if (!fs::is_directory(shared))
    std::printf("note: %s is absent: only tests/vectors are written\n", shared.string().c_str());
}

// The file as `feri convert` writes it: the header's count is the frames read.
fap::Stream read_quietly(const fs::path& p) {
  fap::ReadOptions quiet;
  quiet.on_warning = [](const fap::Diagnostic&) {};
  fap::Stream s = fap::read_stream(p.string(), quiet);
  s.header.declared = int64_t(s.frames.size());
  return s;
}

// The tool's view of FAP n in a frame: its value tokens, or none when it is not transmitted.
std::vector<std::string> tokens_of(const ToolFrame& fr, int fap) {
  size_t at = 0;
  for (int i = 1; i < fap; ++i)
    if (fr.flags[size_t(i - 1)]) at += i == 1 ? 4 : i == 2 ? 6 : 1;
  if (!fr.flags[size_t(fap - 1)]) return {};
  size_t n = fap == 1 ? 4 : fap == 2 ? 6 : 1;
  return {fr.tokens.begin() + long(at), fr.tokens.begin() + long(at + n)};
}

}  // namespace

TEST(Dialects, XfaceLoadsEveryFileWithItsValues) {
  skip_note_when_shared_is_absent();
  int files = 0;
  for (const fs::path& p : dialect_inputs()) {
    SCOPED_TRACE(p.string());
    fap::Stream s = read_quietly(p);
    std::string text = fap::write_string(s, fap::Dialect::Xface);
    std::string why;
    auto got = read_like_xface(text, why);
    ASSERT_TRUE(got) << "Xface would not load it: " << why << "\n" << text.substr(0, 300);
    ++files;
    EXPECT_EQ(got->rate, int64_t(s.header.rate.value()));
    EXPECT_EQ(got->count, int64_t(s.frames.size()));
    EXPECT_EQ(got->name.find_first_of(" \t"), std::string::npos);
    ASSERT_EQ(got->frames.size(), s.frames.size());
    for (size_t k = 0; k < s.frames.size(); ++k) {
      const fap::Frame& want = s.frames[k];
      const ToolFrame& fr = got->frames[k];
      EXPECT_EQ(fr.number, int64_t(k));
      ASSERT_EQ(fr.flags.size(), 68u);
      for (int n = 1; n <= fap::kNumFaps; ++n) {
        auto t = tokens_of(fr, n);
        ASSERT_EQ(!t.empty(), want.has(n)) << "frame " << k << " FAP " << n;
        if (t.empty()) continue;
        if (n == 1) {
          const fap::Viseme& v = want.viseme;
          EXPECT_EQ((std::vector<int>{std::atoi(t[0].c_str()), std::atoi(t[1].c_str()), std::atoi(t[2].c_str()),
                                      std::atoi(t[3].c_str())}),
                    (std::vector<int>{v.select1, v.select2, v.blend, v.def}));
        } else if (n == 2) {
          const fap::Expression& x = want.expression;
          std::vector<int> f;
          for (const auto& tok : t) f.push_back(std::atoi(tok.c_str()));
          EXPECT_EQ(f, (std::vector<int>{x.select1, x.intensity1, x.select2, x.intensity2, x.init_face, x.def}));
        } else {
          // atof to a float: the value as written, to float precision.
          EXPECT_EQ(float(std::atof(t[0].c_str())), float(want.value(n))) << "frame " << k << " FAP " << n;
        }
      }
    }
  }
  EXPECT_GE(files, 15);
}

TEST(Dialects, GretaLoadsEveryFileWithItsValues) {
  skip_note_when_shared_is_absent();
  int files = 0;
  for (const fs::path& p : dialect_inputs()) {
    SCOPED_TRACE(p.string());
    fap::Stream s = read_quietly(p);
    std::string text = fap::write_string(s, fap::Dialect::Greta);
    std::string why;
    auto got = read_like_greta(text, why);
    ASSERT_TRUE(got) << "GRETA would not load it: " << why << "\n" << text.substr(0, 300);
    ++files;
    ASSERT_EQ(got->frames.size(), s.frames.size());
    for (size_t k = 0; k < s.frames.size(); ++k) {
      const fap::Frame& want = s.frames[k];
      const ToolFrame& fr = got->frames[k];
      EXPECT_EQ(fr.number, int64_t(k));
      ASSERT_EQ(fr.flags.size(), 69u);
      EXPECT_FALSE(fr.flags[68]);
      for (int n = 1; n <= fap::kNumFaps; ++n) {
        auto t = tokens_of(fr, n);
        bool sent = want.has(n) && n > 2;  // GRETA cannot hold FAP 1/2: the writer drops them
        ASSERT_EQ(!t.empty(), sent) << "frame " << k << " FAP " << n;
        if (sent) EXPECT_EQ(*java_int(t[0]), std::llround(want.value(n))) << "frame " << k << " FAP " << n;
      }
    }
  }
  EXPECT_GE(files, 15);
}

// The readers of this test refuse what the spec says the tools refuse.
TEST(Dialects, TheTestReadersRefuseWhatTheToolsCannotLoad) {
  std::string why;
  std::string spaced = "2.1 AU Interpolation 25 1\n" + mask({3}) + "\n0 5\n";
  EXPECT_FALSE(read_like_xface(spaced, why));  // the name's second word is taken as the rate
  std::string decimal = "2.1 x 25 1\n" + mask({3}, 69) + "\n0 5.5\n";
  EXPECT_FALSE(read_like_greta(decimal, why));
  std::string blank = "2.1 x 25 1\n\n" + mask({3}, 69) + "\n0 5\n";
  EXPECT_FALSE(read_like_greta(blank, why));
  std::string past = "2.1 x 25 1\n" + mask({3}) + "\n1 5\n";
  EXPECT_FALSE(read_like_xface(past, why));  // frame number past the declared count
}

TEST(Dialects, XfaceNameIsOneTokenAndDecimalsStay) {
  fap::Stream s;
  s.header.name = "AU Interpolation\t1111.fap";
  s.header.rate = {25, 1};
  fap::Frame f;
  f.set(3, 12.75);
  f.set(4, -0.5);
  s.frames.push_back(f);
  s.header.declared = 1;
  std::string text = fap::write_string(s, fap::Dialect::Xface);
  EXPECT_EQ(text.substr(0, text.find('\n')), "2.1 AU_Interpolation_1111.fap 25 1");
  EXPECT_NE(text.find("0 12.75 -0.5\n"), std::string::npos) << text;
  s.header.name = std::string(300, 'n');
  std::string longer = fap::write_string(s, fap::Dialect::Xface);
  EXPECT_EQ(longer.find(' ', 4), 4 + 254u);
}
