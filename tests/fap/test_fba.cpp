// The FBA codec: round trips within half a quantiser step, the coder's corners (stuffing,
// model halving), bit vectors derived by hand from the syntax tables, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "fap/fba_internal.h"
#include "tests/fap/test_util.h"

namespace {

using feri_test::slurp;

// Every value within half a step of the input (exact at fap_quant 0), masks kept.
void expect_round_trip(const fap::Stream& in, const fap::FbaOptions& o, const std::string& what) {
  std::string bytes = fap::write_fba(in, o);
  fap::Stream out = fap::read_fba(bytes, what);
  ASSERT_EQ(out.frames.size(), in.frames.size()) << what;
  EXPECT_EQ(out.header.rate, fap::fba::rate_of(fap::fba::rate_code(in.header.rate))) << what;
  for (size_t i = 0; i < in.frames.size(); ++i) {
    const fap::Frame &a = in.frames[i], &b = out.frames[i];
    ASSERT_EQ(a.mask, b.mask) << what << " frame " << i;
    for (int n = 3; n <= fap::kNumFaps; ++n) {
      if (!a.has(n)) continue;
      const double half = o.fap_quant == 0 ? 0.0 : fap::fap_info(n).quant_step * o.fap_quant / 2.0;
      ASSERT_LE(std::fabs(a.value(n) - b.value(n)), half) << what << " frame " << i << " FAP " << n << " q " << o.fap_quant;
    }
    const double half12 = o.fap_quant / 2.0;
    if (a.has(fap::kViseme)) {
      EXPECT_EQ(a.viseme.select1, b.viseme.select1);
      EXPECT_EQ(a.viseme.select2, b.viseme.select2);
      EXPECT_EQ(a.viseme.def, b.viseme.def);
      ASSERT_LE(std::abs(a.viseme.blend - b.viseme.blend), half12) << what << " q " << o.fap_quant;
    }
    if (a.has(fap::kExpression)) {
      EXPECT_EQ(a.expression.select1, b.expression.select1);
      EXPECT_EQ(a.expression.select2, b.expression.select2);
      EXPECT_EQ(a.expression.init_face, b.expression.init_face);
      EXPECT_EQ(a.expression.def, b.expression.def);
      ASSERT_LE(std::abs(a.expression.intensity1 - b.expression.intensity1), half12);
      ASSERT_LE(std::abs(a.expression.intensity2 - b.expression.intensity2), half12);
    }
  }
}

fap::FbaOptions quant(int q) {
  fap::FbaOptions o;
  o.fap_quant = q;
  return o;
}

std::vector<fs::path> fap_files() {
  std::vector<fs::path> files;
  for (const fs::path& dir : {fs::path(FERI_SHARED_DIR) / "conformance" / "fap", fs::path(FERI_TEST_VECTORS)})
    if (fs::is_directory(dir))
      for (const auto& e : fs::directory_iterator(dir))
        if (e.path().extension() == ".fap") files.push_back(e.path());
  return files;
}

TEST(Fba, RoundTripOfEveryFapFile) {
  if (!fs::is_directory(fs::path(FERI_SHARED_DIR) / "conformance" / "fap"))
    std::printf("note: %s/conformance/fap is absent: only tests/vectors are round-tripped\n", FERI_SHARED_DIR);
  int tried = 0;
  for (const fs::path& p : fap_files()) {
    fap::ReadOptions quiet;
    quiet.on_warning = [](const fap::Diagnostic&) {};
    fap::Stream s;
    try {
      s = fap::read_stream(p.string(), quiet);
    } catch (const fap::ParseError&) {
      continue;  // the refused vectors
    }
    ++tried;
    for (int q : {0, 1, 2, 7, 31}) {
      // The range codes reach ±1860 levels: fap_quant 0 holds values up to ±1860, the
      // others up to 1860 steps of QP. Beyond, a clear refusal.
      try {
        expect_round_trip(s, quant(q), p.filename().string());
      } catch (const std::invalid_argument& e) {
        double worst = 0;
        for (const fap::Frame& f : s.frames)
          for (int n = 3; n <= fap::kNumFaps; ++n)
            if (f.has(n)) worst = std::max(worst, std::fabs(f.value(n)) / (q ? fap::fap_info(n).quant_step : 1));
        EXPECT_GT(worst, 1800) << p << " q " << q << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find("largest FBA range"), std::string::npos) << e.what();
      }
    }
  }
  EXPECT_GT(tried, 10);
}

fap::Stream random_walk(int frames, std::initializer_list<int> faps, int step, uint32_t seed) {
  fap::Stream s;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> d(-step, step);
  fap::Frame f;
  for (int n : faps) f.set(n, 0);
  for (int i = 0; i < frames; ++i) {
    f.number = i;
    for (int n : faps) f.v[size_t(n - 1)] = std::clamp(f.value(n) + d(rng), -1500.0, 1500.0);
    s.frames.push_back(f);
  }
  return s;
}

TEST(Fba, NinetyThousandPredictiveFramesDoNotDrift) {
  fap::Stream s = random_walk(90000, {3, 19, 48, 51, 60}, 9, 11);
  fap::FbaOptions o = quant(3);
  o.lookahead = 90000;  // one run: the ranges fit the whole hour
  fap::FbaWriter w(nullptr, o);
  w.header(s.header);
  for (const fap::Frame& f : s.frames) w.frame(f);
  w.flush();
  EXPECT_EQ(w.report().intra_planes, 1);
  expect_round_trip(s, o, "walk");
  expect_round_trip(s, quant(3), "walk, default lookahead");
}

TEST(Fba, StreamsThroughFilesLargerThanTheReadersWindow) {
  fap::Stream s = random_walk(20000, {3, 4, 5, 6, 7, 8, 19, 20, 31, 32, 48, 49, 51, 52}, 12, 8);
  feri_test::TempDir t;
  const std::string path = (t / "big.fba").string();
  std::FILE* out = std::fopen(path.c_str(), "wb");
  ASSERT_TRUE(out);
  {
    fap::FbaWriter w(out);
    w.header(s.header);
    for (const fap::Frame& f : s.frames) w.frame(f);
    w.flush();
  }
  std::fclose(out);
  const std::string bytes = slurp(path);
  ASSERT_GT(bytes.size(), size_t(100000));  // the reader refills its 64 KiB window
  const fap::Stream mem = fap::read_fba(bytes, "mem");
  fap::FbaReader r = fap::FbaReader::open(path);
  fap::Frame f;
  size_t i = 0;
  while (r.next(f)) {
    ASSERT_LT(i, mem.frames.size());
    ASSERT_EQ(f, mem.frames[i]) << i;
    ++i;
  }
  EXPECT_EQ(i, s.frames.size());
}

TEST(Fba, IntraEveryN) {
  fap::Stream s = random_walk(100, {3, 4}, 5, 3);
  fap::FbaOptions o = quant(1);
  o.intra_every = 25;
  const std::string bytes = fap::write_fba(s, o);
  fap::FbaReader r = fap::FbaReader::from_memory(bytes, "m");
  fap::Frame f;
  int intra = 0;
  while (r.next(f)) intra += r.plane().intra;
  EXPECT_EQ(intra, 4);
}

TEST(Fba, MaskChangeMidStream) {
  fap::Stream s = random_walk(20, {3, 4, 5}, 5, 4);
  for (size_t i = 10; i < 20; ++i) {
    s.frames[i].mask.reset(3);  // FAP 4 stops
    s.frames[i].set(31, double(i));
  }
  for (int q : {0, 1, 4}) expect_round_trip(s, quant(q), "mask change");
  const std::string bytes = fap::write_fba(s);
  fap::FbaReader r = fap::FbaReader::from_memory(bytes, "m");
  fap::Frame f;
  std::vector<int> intra;
  while (r.next(f))
    if (r.plane().intra) intra.push_back(int(f.number));
  EXPECT_EQ(intra, (std::vector<int>{0, 10}));
}

TEST(Fba, Fap1AndFap2AtEveryQuantiser) {
  fap::Stream s;
  for (int i = 0; i < 64; ++i) {
    fap::Frame f;
    f.number = i;
    f.mask.set(0);
    f.mask.set(1);
    f.viseme = {i % 15, (i * 7) % 15, i, i % 2};
    f.expression = {i % 7, 63 - i, (i * 3) % 7, i, (i / 2) % 2, (i / 3) % 2};
    if (i % 3 == 0) f.set(3, i * 10);
    f.mask.set(2, i % 3 == 0);
    s.frames.push_back(f);
  }
  for (int q = 0; q <= 31; ++q) expect_round_trip(s, quant(q), "fap12");
}

TEST(Fba, SkipFramesKeepFrameNumbers) {
  fap::Stream s = random_walk(5, {3}, 5, 1);
  const int64_t numbers[] = {0, 1, 17, 18, 60};
  for (size_t i = 0; i < 5; ++i) s.frames[i].number = numbers[i];
  fap::Stream out = fap::read_fba(fap::write_fba(s), "skip");
  for (size_t i = 0; i < 5; ++i) EXPECT_EQ(out.frames[i].number, numbers[i]);
}

TEST(Fba, AStreamThatStartsLateKeepsItsFirstFrameNumber) {
  // Found by fuzz_fba_decoder: a first plane with skip_frames 23 decoded to frame 23 and
  // encoded again as frame 0.
  fap::Stream s = random_walk(3, {3}, 5, 1);
  for (size_t i = 0; i < 3; ++i) s.frames[i].number = 23 + int64_t(i);
  fap::Stream out = fap::read_fba(fap::write_fba(s), "late");
  ASSERT_EQ(out.frames.size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(out.frames[i].number, 23 + int64_t(i));
  EXPECT_EQ(fap::read_fba(fap::write_fba(out), "again").frames, out.frames);
}

TEST(Fba, FrameRatesWithFrequencyOffset) {
  for (const char* rate : {"25", "29.97", "23.976", "12.5", "59.94", "1", "255"}) {
    fap::Stream s = random_walk(2, {3}, 5, 1);
    s.header.rate = fap::parse_rate(rate);
    fap::Stream out = fap::read_fba(fap::write_fba(s), "rate");
    EXPECT_EQ(out.header.rate, s.header.rate) << rate;
  }
  EXPECT_TRUE(fap::fba::rate_code(fap::parse_rate("29.97")).offset);
  EXPECT_FALSE(fap::fba::rate_code(fap::Rational{10, 3}).exact);
}

// ---- the arithmetic coder -------------------------------------------------------------

std::string bit_string(std::string_view bytes, int64_t nbits) {
  std::string s;
  for (int64_t i = 0; i < nbits; ++i) s += char('0' + ((uint8_t(bytes[size_t(i / 8)]) >> (7 - i % 8)) & 1));
  return s;
}

TEST(FbaArith, TwentyTwoZerosAreStuffedAndRemoved) {
  // The bottom symbol of a large uniform model codes as a run of 0s.
  fap::fba::BitWriter w;
  fap::fba::Model m(3000, false);
  fap::fba::ArithEncoder a(w);
  for (int i = 0; i < 6; ++i) a.encode(m, 2999);
  a.flush();
  const int64_t nbits = w.bits();
  w.stuff_to_byte();
  std::string bytes = w.bytes();
  ASSERT_GT(a.stuffed(), 0);
  const std::string bits = bit_string(bytes, nbits);
  const size_t run = bits.find(std::string(22, '0'));
  ASSERT_NE(run, std::string::npos);
  EXPECT_EQ(bits[run + 22], '1');  // the stuffing bit
  EXPECT_EQ(bits.find(std::string(23, '0')), std::string::npos);

  fap::fba::BitReader r(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  fap::fba::ArithDecoder d(r);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(d.decode(m), 2999);
  EXPECT_EQ(d.finish(), UINT64_MAX);
  EXPECT_EQ(int64_t(r.pos()), nbits);  // the read-ahead is given back, stuffing included

  // A 0 where the stuffing bit belongs is found.
  bytes[(run + 22) / 8] = char(uint8_t(bytes[(run + 22) / 8]) & ~(0x80 >> ((run + 22) % 8)));
  fap::fba::BitReader r2(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  fap::fba::ArithDecoder d2(r2);
  for (int i = 0; i < 6; ++i) d2.decode(m);
  EXPECT_EQ(d2.finish(), run + 22);
}

TEST(FbaArith, AdaptiveModelsHalveAtTheMaximumTotal) {
  fap::fba::Model m(5, true);
  int halvings = 0, last = m.total();
  for (int i = 0; i < 40000; ++i) {
    m.update(i % 7 == 0 ? 4 : 2);
    ASSERT_LT(m.total(), fap::fba::kMaxTotal);
    halvings += m.total() < last;
    last = m.total();
    for (int s = 0; s < 5; ++s) ASSERT_GE(m.cum(s) - m.cum(s + 1), 1);
  }
  EXPECT_GE(halvings, 3);
  EXPECT_THROW(fap::fba::Model(0, false), std::invalid_argument);
  EXPECT_THROW(fap::fba::Model(fap::fba::kMaxTotal + 1, true), std::invalid_argument);
}

TEST(FbaArith, DivisionByMultiplicationIsExactForEveryTotal) {
  // The coder divides length * cum (length <= 2^16, cum <= total) by the total by a
  // multiplication: every quotient's edges, up to 2^16 and below 2^30.
  for (int n = 1; n <= fap::fba::kMaxTotal; ++n) {
    fap::fba::Model m(n, false);
    const uint32_t top = std::min<uint32_t>(65536, ((uint32_t(1) << 30) - 1) / uint32_t(n));
    for (uint32_t q : {uint32_t(1), uint32_t(n - 1), top / 2, top - 1, top})
      for (uint32_t x : {q * uint32_t(n) - 1, q * uint32_t(n), q * uint32_t(n) + uint32_t(n) - 1}) {
        if (x >= (uint32_t(1) << 30) || x / uint32_t(n) > 65536) continue;
        ASSERT_EQ(m.divide(x), x / uint32_t(n)) << "x " << x << ", total " << n;
      }
  }
  fap::fba::Model a(200, true);
  for (int i = 0; i < 3000; ++i) {
    a.update((i * 37) % 200);
    const uint32_t t = uint32_t(a.total()), x = 65536 * t - 1 - uint32_t(i);
    ASSERT_EQ(a.divide(x), x / t);
    ASSERT_EQ(a.divide(t * 5 - 1), 4u);
  }
}

TEST(Fba, StreamLongEnoughToHalveTheModels) {
  // 5,000 predictive planes of one FAP: its model's total passes 16383 and is halved.
  fap::Stream s = random_walk(5000, {3}, 2, 9);
  for (int q : {0, 1}) expect_round_trip(s, quant(q), "halving");
}

// ---- bit vectors derived from the syntax tables (spec/fba-format.md) -----------------

std::string bytes_of(const std::string& bits) {
  std::string out;
  for (size_t i = 0; i < bits.size(); i += 8) out += char(std::stoi(bits.substr(i, 8), nullptr, 2));
  return out;
}

// One frame, FAP 3 (open_jaw, QP 4) = 8 at fap_quant 1, 25 fps, time code 0:00:00.
std::string intra_plane_bits(const char* pmax_code, const char* data) {
  std::string b;
  b += "1" "01";                                     // is_intra, face_paramset_mask FAPs
  b += "1" "00011001" "0000" "0";                    // is_frame_rate, 25, seconds 0, no offset
  b += "1" "00000" "000000" "1" "000000";            // is_time_code, 0 h 0 min, marker, 0 s
  b += "0";                                          // skip_frames
  b += "00001";                                      // fap_quant 1
  b += "1" "00";                                     // group 1: none
  b += "1" "01" "1000000000000000";                  // group 2: FAP 3 of 16
  for (int g = 3; g <= 10; ++g) b += "1" "00";       // groups 3..10: none
  b += "0" "0" "1111";                               // gender, coding_type, four range flags
  // Each range list: FAPs 3..68 with a marker before every 4th FAP of each group (18
  // markers) and a code for FAP 3 only: level 2 needs imax code 1 (60 levels).
  for (const char* code : {"00001", "00000", pmax_code, "00000"}) {
    b += '1';
    b += code;
    b.append(17, '1');
  }
  b += data;
  return b;
}

std::string end_bits(size_t at) {
  std::string b = "0";
  while ((at + b.size()) % 8) b += "1";
  return b + "00000000000000000000000110110001";  // 0x000001B1
}

TEST(FbaBitVectors, OneFrameIntraPlane) {
  // The FAP segment: symbol 2 (level 2 + imin 0) of a uniform 61-symbol model. With
  // cum[i] = 61 - i: high = 65536*59/61 - 1 = 63386, low = 65536*58/61 = 62312; renormalising
  // sends 1,1,1,1,0 (low 27904, high 62303); the flush sends 1 then the opposite 0.
  std::string bits = "00000000000000000000000110111010" + intra_plane_bits("00000", "1111010");
  bits += end_bits(bits.size());
  fap::Stream s;
  fap::Frame f;
  f.set(3, 8);
  s.frames.push_back(f);
  EXPECT_EQ(bit_string(fap::write_fba(s), int64_t(bits.size())), bits);
  fap::Stream d = fap::read_fba(bytes_of(bits), "hand");
  ASSERT_EQ(d.frames.size(), 1u);
  EXPECT_EQ(d.frames[0].value(3), 8);
  EXPECT_EQ(d.frames[0].mask.count(), 1u);
}

TEST(FbaBitVectors, TwoFramePredictiveStream) {
  // Frame 1: FAP 3 = 12, level 3: the difference 1 needs pmax code 1. Its predictive plane:
  // 0 01 0, then symbol 1 (d + pmin 0) of a fresh adaptive 61-symbol model: high 64460,
  // low 63387 send 1,1,1,1, then one pending opposite (low 29536, high 63903); the flush
  // sends 1 and two opposite 0s.
  std::string bits = "00000000000000000000000110111010" + intra_plane_bits("00001", "1111010");
  bits += "0" "01" "0" "1111100";
  bits += end_bits(bits.size());
  fap::Stream s;
  fap::Frame f;
  f.set(3, 8);
  s.frames.push_back(f);
  f.number = 1;
  f.set(3, 12);
  s.frames.push_back(f);
  EXPECT_EQ(bit_string(fap::write_fba(s), int64_t(bits.size())), bits);
  fap::Stream d = fap::read_fba(bytes_of(bits), "hand");
  ASSERT_EQ(d.frames.size(), 2u);
  EXPECT_EQ(d.frames[1].value(3), 12);
}

TEST(FbaBitVectors, PlaneStartCodesAreSkipped) {
  // Our writer leaves them out; a reader takes them before any plane: directly at a byte
  // boundary, or after stuffing (a 0, then 1s).
  fap::Stream s = random_walk(3, {3, 4}, 7, 2);
  const std::string bytes = fap::write_fba(s);
  std::vector<int64_t> starts;
  int64_t end = 0;
  {
    fap::FbaReader r = fap::FbaReader::from_memory(bytes, "m");
    fap::Frame f;
    while (r.next(f)) {
      starts.push_back(r.plane().first_bit);
      end = r.plane().first_bit + r.plane().bits;
    }
  }
  ASSERT_EQ(starts.size(), 3u);
  const std::string all = bit_string(bytes, int64_t(bytes.size()) * 8);
  const std::string code = "00000000000000000000000110111011";  // 0x000001BB
  std::string bits = all.substr(0, 32) + code + all.substr(32, size_t(starts[1] - 32));
  bits += '0';
  while (bits.size() % 8) bits += '1';
  bits += code + all.substr(size_t(starts[1]), size_t(end - starts[1]));
  bits += end_bits(bits.size());
  const fap::Stream d = fap::read_fba(bytes_of(bits), "codes");
  ASSERT_EQ(d.frames.size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(d.frames[i], fap::read_fba(bytes, "m").frames[i]);
}

// ---- bad input --------------------------------------------------------------------------

std::string error_of(std::string_view bytes) {
  try {
    fap::read_fba(bytes, "bad.fba");
  } catch (const fap::ParseError& e) {
    return e.diagnostic().code + " " + e.diagnostic().message;
  }
  return "no error";
}

TEST(FbaErrors, ClearErrorsWithTheBitOffset) {
  fap::Stream s = random_walk(40, {3, 4, 19, 48}, 30, 5);
  const std::string good = fap::write_fba(s);
  EXPECT_EQ(error_of(good), "no error");
  EXPECT_EQ(error_of(std::string("\0\0\1\xBB", 4) + good.substr(4)).substr(0, 10), "E20 bit 0:");
  EXPECT_EQ(error_of(std::string("\0\0", 2)).substr(0, 3), "E20");
  // Cut inside the first plane's header, then inside its coded data.
  EXPECT_EQ(error_of(good.substr(0, 20)).substr(0, 3), "E21");
  ASSERT_GT(good.size(), 60u);
  std::string e = error_of(good.substr(0, 36));
  EXPECT_TRUE(e.rfind("E22", 0) == 0 || e.rfind("E21", 0) == 0) << e;
  EXPECT_NE(e.find("bit "), std::string::npos) << e;
  // Cut anywhere: an error, never a crash.
  for (size_t n = 0; n < good.size(); ++n) EXPECT_NE(error_of(good.substr(0, n)), "no error") << n;
  // A predictive plane first: start code, then 0 01 0 ...
  EXPECT_EQ(error_of(bytes_of("00000000000000000000000110111010" "00100000")), "E25 bit 32: a predictive plane before any intra plane");
  // BAPs, DCT coding.
  EXPECT_EQ(error_of(bytes_of("00000000000000000000000110111010" "11000000")).substr(0, 11), "E26 bit 33:");
}

TEST(FbaErrors, ArithmeticOverrun) {
  // A plane whose coded segment needs more bits than there are: the flush's bits cut off.
  fap::Stream s;
  fap::Frame f;
  f.set(3, 8);
  s.frames.push_back(f);
  std::string bits = "00000000000000000000000110111010" + intra_plane_bits("00000", "11");
  while (bits.size() % 8) bits += "0";
  EXPECT_EQ(error_of(bytes_of(bits)).substr(0, 3), "E22");
}

TEST(FbaErrors, EncoderRefusals) {
  fap::Stream s;
  fap::Frame f;
  f.set(49, 400000);  // head_yaw beyond 1860 x 170 AU
  s.frames.push_back(f);
  EXPECT_THROW(fap::write_fba(s), std::invalid_argument);
  s.frames[0].set(49, 5000);
  EXPECT_THROW(fap::write_fba(s, quant(0)), std::invalid_argument);  // beyond ±1860 unquantised
  EXPECT_NO_THROW(fap::write_fba(s, quant(1)));
  s.header.rate = {300, 1};
  EXPECT_THROW(fap::write_fba(s), std::invalid_argument);
}

}  // namespace
