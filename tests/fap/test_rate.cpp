// Exact frame rates: parse_rate and format_rate.
#include "test_util.h"

using fap::Rational;

TEST(Rate, DecimalsAndNtsc) {
  EXPECT_EQ(fap::parse_rate("25"), (Rational{25, 1}));
  EXPECT_EQ(fap::parse_rate("30"), (Rational{30, 1}));
  EXPECT_EQ(fap::parse_rate("10"), (Rational{10, 1}));
  EXPECT_EQ(fap::parse_rate("+25"), (Rational{25, 1}));
  EXPECT_EQ(fap::parse_rate("25.0"), (Rational{25, 1}));
  EXPECT_EQ(fap::parse_rate("29.97"), (Rational{30000, 1001}));
  EXPECT_EQ(fap::parse_rate("29.970"), (Rational{30000, 1001}));
  EXPECT_EQ(fap::parse_rate("23.976"), (Rational{24000, 1001}));
  EXPECT_EQ(fap::parse_rate("59.94"), (Rational{60000, 1001}));
  EXPECT_EQ(fap::parse_rate("119.88"), (Rational{120000, 1001}));
  EXPECT_EQ(fap::parse_rate("12.5"), (Rational{25, 2}));
  EXPECT_EQ(fap::parse_rate("0.5"), (Rational{1, 2}));
  EXPECT_EQ(fap::parse_rate("7.25"), (Rational{29, 4}));
  // More than 3 decimals is taken exactly, not as NTSC.
  EXPECT_EQ(fap::parse_rate("29.9700"), (Rational{2997, 100}));
  EXPECT_DOUBLE_EQ(fap::parse_rate("29.97").value(), 30000.0 / 1001.0);
}

TEST(Rate, Fractions) {
  EXPECT_EQ(fap::parse_rate("30000/1001"), (Rational{30000, 1001}));
  EXPECT_EQ(fap::parse_rate("25/1"), (Rational{25, 1}));
  EXPECT_EQ(fap::parse_rate("50/2"), (Rational{25, 1}));  // reduced
  EXPECT_EQ(fap::parse_rate("25/2"), (Rational{25, 2}));
}

TEST(Rate, BadInputsThrow) {
  for (const char* bad : {"", "0", "0.0", "-5", "-25", "abc", "25fps", "25 ", " 25", "2 5", "1/0", "0/1", "-1/2", "1/-2",
                          "1/", "/2", "inf", "nan", "1e3", "25..0", "99999999999", "0x19", "."}) {
    EXPECT_THROW(fap::parse_rate(bad), std::invalid_argument) << "'" << bad << "'";
  }
  try {
    fap::parse_rate("fast");
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'fast'"), std::string::npos) << e.what();
  }
}

TEST(Rate, FormatRate) {
  EXPECT_EQ(fap::format_rate({25, 1}), "25");
  EXPECT_EQ(fap::format_rate({30000, 1001}), "29.97");
  EXPECT_EQ(fap::format_rate({24000, 1001}), "23.976");
  EXPECT_EQ(fap::format_rate({60000, 1001}), "59.94");
  EXPECT_EQ(fap::format_rate({120000, 1001}), "119.88");
  EXPECT_EQ(fap::format_rate({25, 2}), "12.5");
  EXPECT_EQ(fap::format_rate({1, 8}), "0.125");
  EXPECT_EQ(fap::format_rate({2997, 100}), "29.9700");  // "29.97" is read as 30000/1001
}

TEST(Rate, FormatRateRoundTrips) {
  for (Rational r : std::vector<Rational>{{25, 1}, {30, 1}, {1, 1}, {1000, 1}, {30000, 1001}, {24000, 1001}, {48000, 1001},
                                          {60000, 1001}, {120000, 1001}, {25, 2}, {1, 2}, {15, 4}, {1, 8}, {3, 20}}) {
    EXPECT_EQ(fap::parse_rate(fap::format_rate(r)), r) << r.num << "/" << r.den << " -> " << fap::format_rate(r);
  }
  for (const char* s : {"25", "29.97", "23.976", "59.94", "12.5", "0.125", "10", "47.952"})
    EXPECT_EQ(fap::format_rate(fap::parse_rate(s)), s);
}

// Found by fuzz_fap_reader (tests/fuzz/crashes): what parse_rate accepts, format_rate must
// write back exactly, or the canonical writer changes the stream's rate.
TEST(Rate, EveryAcceptedRateRoundTrips) {
  int accepted = 0;
  for (const char* s : {"2.5255211324", "123456789.5", "1.000000001", "999999999", "29.9700", "23.9760"}) {
    fap::Rational r;
    try {
      r = fap::parse_rate(s);
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos) << e.what();  // refusing is fine, saying what
      continue;
    }
    ++accepted;
    EXPECT_EQ(fap::parse_rate(fap::format_rate(r)), r) << s << " -> " << fap::format_rate(r);
  }
  EXPECT_GE(accepted, 5);  // all but the ten-decimal one fit the exact computation
}

// Ten integer digits and ten decimals overflow int64 in the exact computation: refuse or
// compute right, never a wrong rate.
TEST(Rate, ManyDigitsDoNotOverflow) {
  try {
    fap::Rational r = fap::parse_rate("9999999999.9999999999");
    EXPECT_NEAR(r.value(), 1e10, 1.0) << r.num << "/" << r.den;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("9999999999.9999999999"), std::string::npos) << e.what();
  }
}

TEST(Resampler, InterpolatesBetweenTheInputFramesAroundEachOutputTime) {
  // 25 -> 50 fps over 3 frames of FAP 3 = 0, 10, 40: 5 output frames, halfway values between.
  fap::Resampler r({25, 1}, {50, 1}, 3);
  ASSERT_EQ(r.output_frames(), 5);
  std::vector<double> got;
  for (double v : {0.0, 10.0, 40.0}) {
    fap::Frame f;
    f.set(3, v);
    for (const fap::Frame& o : r.push(f)) got.push_back(o.value(3));
  }
  EXPECT_TRUE(r.finish().empty());
  EXPECT_EQ(got, (std::vector<double>{0, 5, 10, 25, 40}));
}

TEST(Resampler, HoldsTheLastFrameWhenTheInputEndsEarly) {
  // Declared 4 input frames, only 2 arrive: the outputs still due hold the last one.
  fap::Resampler r({25, 1}, {25, 1}, 4);
  fap::Frame f;
  f.set(3, 7);
  EXPECT_EQ(r.push(f).size(), 1u);
  f.set(3, 9);
  EXPECT_EQ(r.push(f).size(), 1u);
  const std::vector<fap::Frame>& rest = r.finish();
  ASSERT_EQ(rest.size(), 2u);
  EXPECT_EQ(rest[1].value(3), 9);
}
