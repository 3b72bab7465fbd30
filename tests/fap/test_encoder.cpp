// FAPU and the FAP encoder, on hand-computed cases.
//
// The neutral face used here (face frame: x to the face's left, y up, z forward) is chosen
// so that every FAPU is a power of two over 1024 and every expected value is exact:
//   3.1 (left upper eyelid) y = 100, 3.3 (left lower eyelid) y = 92: IRISD0 = 8   -> IRISD = 8/1024  = 1/128
//   3.5 (left pupil) x = 32, 3.6 (right pupil) x = -32:              ES0 = 64    -> ES    = 64/1024 = 1/16
//   3.5 y = 96, 9.15 (nose bottom) y = 64:                          ENS0 = 32   -> ENS   = 32/1024 = 1/32
//   9.15 y = 64, 2.2 (inner upper lip middle) y = 48:               MNS0 = 16   -> MNS   = 16/1024 = 1/64
//   8.3 (left outer lip corner) x = 24, 8.4 x = -24:                MW0 = 48    -> MW    = 48/1024 = 3/64
#include <cmath>
#include <set>

#include "test_util.h"

using fap::FeaturePoints;
using fap::Vec3;

namespace {

FeaturePoints neutral_fapu_points() {
  return {{"3.1", {30, 100, 0}}, {"3.3", {30, 92, 0}}, {"3.5", {32, 96, 0}}, {"3.6", {-32, 96, 0}},
          {"9.15", {0, 64, 0}},  {"2.2", {0, 48, 0}},  {"8.3", {24, 40, 0}}, {"8.4", {-24, 40, 0}}};
}

// Every feature point the project knows, at distinct positions, with the FAPU points above.
FeaturePoints neutral_all() {
  FeaturePoints fp;
  int i = 0;
  for (const auto& p : fap::feature_point_table()) {
    ++i;
    fp[p.id] = Vec3{double(i % 7) * 3 - 9, double(i % 11) * 5, double(i % 5)};
  }
  for (const auto& [id, v] : neutral_fapu_points()) fp[id] = v;
  return fp;
}

fap::Fapu fapu() { return fap::compute_fapu(neutral_fapu_points()); }

FeaturePoints moved(FeaturePoints fp, const std::string& id, Vec3 d) {
  Vec3& p = fp.at(id);
  p.x += d.x;
  p.y += d.y;
  p.z += d.z;
  return fp;
}

}  // namespace

TEST(Fapu, FromFeaturePointsByTheStandardFormulas) {
  fap::Fapu u = fapu();
  EXPECT_DOUBLE_EQ(u.irisd, 1.0 / 128);
  EXPECT_DOUBLE_EQ(u.es, 1.0 / 16);
  EXPECT_DOUBLE_EQ(u.ens, 1.0 / 32);
  EXPECT_DOUBLE_EQ(u.mns, 1.0 / 64);
  EXPECT_DOUBLE_EQ(u.mw, 3.0 / 64);
  EXPECT_DOUBLE_EQ(u.of(fap::Unit::IRISD), 1.0 / 128);
  EXPECT_DOUBLE_EQ(u.of(fap::Unit::ES), 1.0 / 16);
  EXPECT_DOUBLE_EQ(u.of(fap::Unit::ENS), 1.0 / 32);
  EXPECT_DOUBLE_EQ(u.of(fap::Unit::MNS), 1.0 / 64);
  EXPECT_DOUBLE_EQ(u.of(fap::Unit::MW), 3.0 / 64);
  EXPECT_DOUBLE_EQ(u.of(fap::Unit::AU), 1e-5);
  EXPECT_EQ(u.of(fap::Unit::None), 0);
}

TEST(Fapu, MissingPointOrNonPositiveDistanceThrows) {
  FeaturePoints fp = neutral_fapu_points();
  fp.erase("9.15");
  try {
    fap::compute_fapu(fp);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("9.15"), std::string::npos) << e.what();
  }
  // Pupils swapped (image frame, x to the viewer's right): ES0 would be negative.
  fp = neutral_fapu_points();
  std::swap(fp["3.5"].x, fp["3.6"].x);
  try {
    fap::compute_fapu(fp);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ES0"), std::string::npos) << e.what();
  }
  // Upside down (y down): IRISD0 negative.
  fp = neutral_fapu_points();
  for (auto& [id, p] : fp) p.y = -p.y;
  EXPECT_THROW(fap::compute_fapu(fp), std::invalid_argument);
}

TEST(Encoder, HandComputedDisplacements) {
  const fap::Fapu u = fapu();
  const FeaturePoints n = neutral_all();
  struct Case {
    const char* point;
    Vec3 d;
    int fap;
    double expected;  // worked out in the comment
  };
  for (const Case& c : std::vector<Case>{
           // open_jaw (3, 2.1, MNS, down): chin 0.5 down: 0.5 / (1/64) = 32
           {"2.1", {0, -0.5, 0}, 3, 32},
           // lower_t_midlip (4, 2.2, MNS, down): 0.25 up: -0.25 / (1/64) = -16
           {"2.2", {0, 0.25, 0}, 4, -16},
           // stretch_l_cornerlip (6, 2.4, MW, left = +x): 0.75 / (3/64) = 16
           {"2.4", {0.75, 0, 0}, 6, 16},
           // stretch_r_cornerlip (7, 2.5, MW, right = -x): x -0.75: 16
           {"2.5", {-0.75, 0, 0}, 7, 16},
           // close_t_l_eyelid (19, 3.1, IRISD, down): 0.5 down: 0.5 / (1/128) = 64 (MNS would give 32)
           {"3.1", {0, -0.5, 0}, 19, 64},
           // raise_l_i_eyebrow (31, 4.1, ENS, up): 1 up: 1 / (1/32) = 32
           {"4.1", {0, 1, 0}, 31, 32},
           // squeeze_l_eyebrow (37, 4.1, ES, right = -x): x -0.25: 0.25 / (1/16) = 4
           {"4.1", {-0.25, 0, 0}, 37, 4},
           // thrust_jaw (14, 2.1, MNS, forward = +z): 0.125 / (1/64) = 8
           {"2.1", {0, 0, 0.125}, 14, 8},
           // push_b_lip (16, 2.3, MNS, forward): z -0.0625: -4
           {"2.3", {0, 0, -0.0625}, 16, -4},
           // raise_l_cornerlip_o (59, 8.3, MNS, up): 0.5 up: 32 (8.3 is also an MW point; only
           // the current position moves, the FAPU stays the neutral one)
           {"8.3", {0, 0.5, 0}, 59, 32},
           // pull_r_ear (68, 10.4, ENS, right = -x): x -2: 2 / (1/32) = 64
           {"10.4", {-2, 0, 0}, 68, 64},
       }) {
    SCOPED_TRACE(std::string("FAP ") + std::to_string(c.fap) + " at " + c.point);
    fap::Frame f = fap::encode_displacements(n, moved(n, c.point, c.d), u);
    ASSERT_TRUE(f.has(c.fap));
    EXPECT_EQ(f.value(c.fap), c.expected);
    // Every other encoded FAP is 0: nothing else moved.
    for (int k = 3; k <= 68; ++k)
      if (k != c.fap && f.has(k)) {
        EXPECT_EQ(f.value(k), 0) << "FAP " << k;
      }
  }
}

TEST(Encoder, TwoComponentsOfOnePoint) {
  const FeaturePoints n = neutral_all();
  // Left inner lip corner 2.4 moves left 0.75 and up 0.25:
  // stretch_l_cornerlip (6, MW) = 0.75 / (3/64) = 16, raise_l_cornerlip (12, MNS) = 0.25 / (1/64) = 16.
  fap::Frame f = fap::encode_displacements(n, moved(n, "2.4", {0.75, 0.25, 0}), fapu());
  EXPECT_EQ(f.value(6), 16);
  EXPECT_EQ(f.value(12), 16);
}

TEST(Encoder, RoundingAndUnrounded) {
  const FeaturePoints n = neutral_all();
  // Chin 0.51 down: 0.51 * 64 = 32.64 -> 33 rounded.
  FeaturePoints c = moved(n, "2.1", {0, -0.51, 0});
  EXPECT_EQ(fap::encode_displacements(n, c, fapu()).value(3), 33);
  fap::EncodeOptions raw;
  raw.round = false;
  EXPECT_NEAR(fap::encode_displacements(n, c, fapu(), raw).value(3), 32.64, 1e-9);
  // Lower lip a hair up, rounding to zero: 0 not -0 (the writer would print "-0" otherwise).
  fap::Frame z = fap::encode_displacements(n, moved(n, "2.2", {0, 0.001, 0}), fapu());
  EXPECT_EQ(z.value(4), 0);
  EXPECT_FALSE(std::signbit(z.value(4)));
}

TEST(Encoder, UnidirectionalFapsClampAtZero) {
  const FeaturePoints n = neutral_all();
  // Chin 0.5 up: open_jaw would be -32: clamped to 0 (still transmitted).
  fap::Frame f = fap::encode_displacements(n, moved(n, "2.1", {0, 0.5, -0.25}), fapu());
  ASSERT_TRUE(f.has(3));
  EXPECT_EQ(f.value(3), 0);
  EXPECT_FALSE(std::signbit(f.value(3)));
  // thrust_jaw (14, U): z -0.25 would be -16: clamped.
  EXPECT_EQ(f.value(14), 0);
  // lift_l_cheek (41, 5.3, ENS, U): 1 down would be -32.
  fap::Frame g = fap::encode_displacements(n, moved(n, "5.3", {0, -1, 0}), fapu());
  ASSERT_TRUE(g.has(41));
  EXPECT_EQ(g.value(41), 0);
  // Bidirectional FAPs keep their sign: depress_chin (18, 2.10, up) 0.5 down: -32.
  fap::Frame h = fap::encode_displacements(n, moved(n, "2.10", {0, -0.5, 0}), fapu());
  EXPECT_EQ(h.value(18), -32);
}

TEST(Encoder, FapsWhosePointIsMissingStayMasked) {
  FeaturePoints n = neutral_fapu_points();
  n["2.1"] = {0, 0, 0};
  FeaturePoints c = moved(n, "2.1", {0, -0.5, 0});
  c.erase("2.2");  // in neutral only: FAPs of 2.2 (4, 17) cannot be observed
  fap::Frame f = fap::encode_displacements(n, c, fapu());
  // Of all the displacement FAPs only those of 2.1 (3, 14, 15) and those of 8.3/8.4
  // (53, 54, 59, 60) and 3.1/3.3/3.5/3.6 (19, 21, 29, 30 have points; 29/30 have no axis)
  // are present in both sets.
  std::set<int> want = {3, 14, 15, 19, 21, 53, 54, 59, 60};
  for (int k = 1; k <= 68; ++k) EXPECT_EQ(f.has(k), want.count(k) == 1) << "FAP " << k;
  EXPECT_EQ(f.value(3), 32);
  EXPECT_FALSE(f.has(1));
  EXPECT_FALSE(f.has(2));
  EXPECT_FALSE(f.has(47));  // tongue_roll: a rotation
  EXPECT_FALSE(f.has(48));  // head_pitch: a rotation
  // Nothing in common: nothing transmitted.
  EXPECT_TRUE(fap::encode_displacements(n, {}, fapu()).mask.none());
}

// displacement() is the inverse: moving a point by displacement(fap, v) encodes back to v.
TEST(Encoder, DisplacementThenEncodeRoundTrips) {
  const fap::Fapu u = fapu();
  const FeaturePoints n = neutral_all();
  fap::EncodeOptions raw;
  raw.round = false;
  int tested = 0;
  for (const auto& fi : fap::fap_table()) {
    if (fi.axis == fap::Axis::None || !*fi.feature_point) continue;
    for (double v : {40.0, -40.0, 7.5}) {
      if (!fi.bidirectional && v < 0) continue;
      Vec3 d = fap::displacement(fi.number, v, u);
      double len = std::abs(d.x) + std::abs(d.y) + std::abs(d.z);
      EXPECT_NEAR(len, std::abs(v) * u.of(fi.unit), 1e-12) << fi.name;
      fap::Frame f = fap::encode_displacements(n, moved(n, fi.feature_point, d), u, raw);
      ASSERT_TRUE(f.has(fi.number)) << fi.name;
      EXPECT_NEAR(f.value(fi.number), v, 1e-9) << fi.name;
      fap::Frame r = fap::encode_displacements(n, moved(n, fi.feature_point, d), u);
      EXPECT_EQ(r.value(fi.number), std::round(v)) << fi.name;
    }
    ++tested;
  }
  EXPECT_GE(tested, 50);
  // By hand: open_jaw 32 is the chin 0.5 down; stretch_r_cornerlip 16 is 0.75 towards -x.
  Vec3 a = fap::displacement(3, 32, u);
  EXPECT_DOUBLE_EQ(a.y, -0.5);
  EXPECT_EQ(a.x, 0);
  EXPECT_EQ(a.z, 0);
  Vec3 b = fap::displacement(7, 16, u);
  EXPECT_DOUBLE_EQ(b.x, -0.75);
  // A rotation moves no point.
  Vec3 r = fap::displacement(48, 1000, u);
  EXPECT_EQ(r.x, 0);
  EXPECT_EQ(r.y, 0);
  EXPECT_EQ(r.z, 0);
}

TEST(Encoder, EncodeRotation) {
  // head_pitch 0.01 rad = 0.01 / 1e-5 AU = 1000
  EXPECT_EQ(fap::encode_rotation(48, 0.01), 1000);
  // head_yaw -0.0123456 rad = -1234.56 AU -> -1235
  EXPECT_EQ(fap::encode_rotation(49, -0.0123456), -1235);
  fap::EncodeOptions raw;
  raw.round = false;
  EXPECT_NEAR(fap::encode_rotation(49, -0.0123456, raw), -1234.56, 1e-6);
  // yaw_l_eyeball 0.2 rad = 20000
  EXPECT_EQ(fap::encode_rotation(23, 0.2), 20000);
  // tongue_roll is unidirectional: clamped at 0
  EXPECT_EQ(fap::encode_rotation(47, -0.01), 0);
  EXPECT_FALSE(std::signbit(fap::encode_rotation(47, -0.01)));
  EXPECT_EQ(fap::encode_rotation(47, 0.005), 500);
  // Tiny negative rounds to 0, not -0.
  EXPECT_FALSE(std::signbit(fap::encode_rotation(48, -1e-7)));
  EXPECT_THROW(fap::encode_rotation(3, 0.1), std::invalid_argument);  // open_jaw is no rotation
  EXPECT_THROW(fap::encode_rotation(69, 0.1), std::out_of_range);
}
