// Masked-out FAPs resolved by policy: hold, zero, interpolate. Masks are kept.
#include "test_util.h"

using namespace feri_test;

namespace {

fap::Frame frame(int64_t number, std::initializer_list<std::pair<int, double>> values) {
  fap::Frame f;
  f.number = number;
  for (auto [n, v] : values) f.set(n, v);
  return f;
}

}  // namespace

TEST(Resolver, HoldKeepsTheLastTransmittedValueAndZeroBefore) {
  fap::Resolver r(fap::Policy::Hold);
  fap::Frame a = r.resolve(frame(0, {{3, 10}, {4, -5}}));
  EXPECT_EQ(a.value(3), 10);
  EXPECT_EQ(a.value(4), -5);
  EXPECT_EQ(a.value(5), 0);  // never transmitted yet
  fap::Frame b = r.resolve(frame(1, {{4, 7}}));
  EXPECT_EQ(b.value(3), 10);  // held
  EXPECT_EQ(b.value(4), 7);
  EXPECT_EQ(b.value(5), 0);
  fap::Frame c = r.resolve(frame(2, {{5, 1}}));
  EXPECT_EQ(c.value(3), 10);  // held across two frames
  EXPECT_EQ(c.value(4), 7);
  EXPECT_EQ(c.value(5), 1);
  fap::Frame d = r.resolve(frame(3, {{3, 0}}));
  EXPECT_EQ(d.value(3), 0);  // a transmitted 0 is a value like any other
  EXPECT_EQ(d.value(5), 1);
  EXPECT_EQ(r.known().count(), 3u);
  EXPECT_TRUE(r.known()[2] && r.known()[3] && r.known()[4]);
}

TEST(Resolver, MasksAndNumbersAreKept) {
  for (auto p : {fap::Policy::Hold, fap::Policy::Zero, fap::Policy::Interpolate}) {
    fap::Resolver r(p);
    fap::Frame in1 = frame(7, {{6, 50}, {3, 2}});
    fap::Frame in2 = frame(9, {{4, 1}});
    fap::Frame o1 = r.resolve(in1);
    fap::Frame o2 = r.resolve(in2);
    EXPECT_EQ(o1.mask, in1.mask) << fap::policy_name(p);
    EXPECT_EQ(o2.mask, in2.mask) << fap::policy_name(p);
    EXPECT_EQ(o1.number, 7);
    EXPECT_EQ(o2.number, 9);
    EXPECT_EQ(o2.value(4), 1);  // transmitted values pass through
  }
}

TEST(Resolver, ZeroSetsMaskedFapsToZero) {
  fap::Resolver r(fap::Policy::Zero);
  fap::Frame in = frame(0, {{3, 10}});
  in.mask.set(0);
  in.viseme = {3, 4, 20, 1};
  r.resolve(in);
  fap::Frame b = r.resolve(frame(1, {{4, 2}}));
  EXPECT_EQ(b.value(3), 0);
  EXPECT_EQ(b.value(4), 2);
  EXPECT_EQ(b.viseme, fap::Viseme{});
}

TEST(Resolver, HoldKeepsVisemeAndExpression) {
  fap::Resolver r(fap::Policy::Hold);
  fap::Frame in = frame(0, {});
  in.mask.set(0);
  in.viseme = {3, 4, 20, 1};
  in.mask.set(1);
  in.expression = {1, 40, 0, 0, 0, 0};
  r.resolve(in);
  fap::Frame b = r.resolve(frame(1, {{3, 1}}));
  EXPECT_EQ(b.viseme, (fap::Viseme{3, 4, 20, 1}));
  EXPECT_EQ(b.expression, (fap::Expression{1, 40, 0, 0, 0, 0}));
  EXPECT_FALSE(b.has(1));
  EXPECT_TRUE(r.known()[0] && r.known()[1]);
}

TEST(Resolver, InterpolateFromMirrorThenCounterpartElseHold) {
  fap::Resolver r(fap::Policy::Interpolate);
  // Frame 0: FAP 6 (stretch_l_cornerlip) and FAP 4 (lower_t_midlip) and FAP 3 transmitted.
  fap::Frame a = r.resolve(frame(0, {{6, 50}, {4, 30}, {3, 100}}));
  EXPECT_EQ(a.value(7), 50);   // stretch_r_cornerlip from its mirror 6
  EXPECT_EQ(a.value(51), 30);  // lower_t_midlip_o (no mirror) from its inner counterpart 4
  EXPECT_EQ(a.value(53), 50);  // stretch_l_cornerlip_o: mirror 54 is masked, counterpart 6 is sent
  EXPECT_EQ(a.value(54), 0);   // stretch_r_cornerlip_o: mirror 53 masked, counterpart 7 masked: hold (0)
  EXPECT_EQ(a.value(5), 0);    // raise_b_midlip: no mirror, counterpart 52 masked, never known
  EXPECT_TRUE(r.known()[6]);   // 7 counts as known
  EXPECT_TRUE(r.known()[50]);  // 51
  EXPECT_FALSE(r.known()[53]); // 54
  // Frame 1: nothing of the above transmitted except 54 (mirror first: 53 from 54).
  fap::Frame b = r.resolve(frame(1, {{54, -8}, {7, 20}}));
  EXPECT_EQ(b.value(53), -8);  // from mirror 54, ahead of counterpart 6
  EXPECT_EQ(b.value(6), 20);   // from mirror 7
  EXPECT_EQ(b.value(3), 100);  // open_jaw: no partner at all: held
  EXPECT_EQ(b.value(4), 30);   // 4: counterpart 51 masked: held
  EXPECT_EQ(b.value(51), 30);  // 51: counterpart 4 masked: held (its interpolated value)
  // Inner from outer too: 4 from 51.
  fap::Frame c = r.resolve(frame(2, {{51, 9}}));
  EXPECT_EQ(c.value(4), 9);
  // Eyebrows and eyelids mirror as well.
  fap::Frame d = r.resolve(frame(3, {{31, 77}, {19, 5}}));
  EXPECT_EQ(d.value(32), 77);
  EXPECT_EQ(d.value(20), 5);
}

TEST(Resolver, PolicyNames) {
  for (auto p : {fap::Policy::Hold, fap::Policy::Zero, fap::Policy::Interpolate})
    EXPECT_EQ(fap::parse_policy(fap::policy_name(p)), p);
  EXPECT_STREQ(fap::policy_name(fap::Policy::Hold), "hold");
  EXPECT_THROW(fap::parse_policy("mirror"), std::invalid_argument);
  EXPECT_EQ(fap::Resolver().resolve(frame(0, {})).value(3), 0);  // default policy: hold
}

TEST(Resolver, PolicyTableNamesEveryPolicyOnce) {
  ASSERT_EQ(fap::policy_table().size(), 3u);
  for (const fap::PolicyInfo& p : fap::policy_table()) {
    EXPECT_EQ(fap::parse_policy(p.name), p.policy);
    EXPECT_STREQ(fap::policy_name(p.policy), p.name);
    EXPECT_STRNE(p.summary, "");
  }
  try {
    fap::parse_policy("mirror");
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown policy 'mirror' (expected hold, zero or interpolate)");
  }
}
