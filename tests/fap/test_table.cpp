// The FAP table: 68 entries, in agreement with the reference table entry by entry.
#include <set>

#include "test_util.h"

using namespace feri_test;

namespace {

std::vector<std::string> split_tabs(const std::string& l) {
  std::vector<std::string> f;
  std::string cur;
  for (char c : l) {
    if (c == '\t') {
      f.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  f.push_back(cur);
  return f;
}

std::string first_word(const std::string& s) { return s.substr(0, s.find(' ')); }
int num_or_zero(const std::string& s) { return s == "-" || s == "na" ? 0 : std::stoi(s); }
std::string na_empty(const std::string& s) { return s == "na" ? "" : s; }

}  // namespace

TEST(Table, Has68EntriesNumberedInOrder) {
  auto t = fap::fap_table();
  ASSERT_EQ(t.size(), 68u);
  for (int i = 0; i < 68; ++i) {
    EXPECT_EQ(t[size_t(i)].number, i + 1);
    EXPECT_EQ(&fap::fap_info(i + 1), &t[size_t(i)]);
  }
  EXPECT_STREQ(fap::fap_info(fap::kViseme).name, "viseme");
  EXPECT_STREQ(fap::fap_info(fap::kExpression).name, "expression");
  EXPECT_THROW(fap::fap_info(0), std::out_of_range);
  EXPECT_THROW(fap::fap_info(69), std::out_of_range);
  EXPECT_THROW(fap::fap_info(-1), std::out_of_range);
}

// Every column against ../shared/reference/fap_table.tsv, read at test time.
TEST(Table, AgreesWithReferenceTable) {
  fs::path ref = fs::path(FERI_SHARED_DIR) / "reference" / "fap_table.tsv";
  if (!fs::exists(ref)) GTEST_SKIP() << ref << " is absent (no ../shared on this machine): reference comparison skipped";
  int rows = 0;
  for (const std::string& l : lines_of(slurp(ref))) {
    if (l.empty() || l[0] == '#') continue;
    auto f = split_tabs(l);
    ASSERT_GE(f.size(), 11u) << l;
    int n = std::stoi(f[0]);
    ASSERT_GE(n, 1);
    ASSERT_LE(n, 68);
    ++rows;
    const fap::FapInfo& fi = fap::fap_info(n);
    SCOPED_TRACE("FAP " + std::to_string(n) + " " + f[1]);
    EXPECT_EQ(fi.name, f[1]);
    // The reference's FAPU column (not the xface column: FAP 19 is IRISD there).
    EXPECT_EQ(std::string(fap::unit_name(fi.unit)), f[2] == "na" ? "-" : f[2]);
    if (f[3] != "na") {
      EXPECT_EQ(fi.bidirectional, f[3] == "B") << "U/B column " << f[3];
    }
    EXPECT_EQ(std::string(fi.direction), na_empty(f[4]));
    EXPECT_EQ(std::string(fi.feature_point), na_empty(f[5]));
    EXPECT_EQ(fi.quant_step, std::stoi(f[6]));
    EXPECT_EQ(fi.intra_max, num_or_zero(first_word(f[9])));
    EXPECT_EQ(fi.inter_max, num_or_zero(first_word(f[10])));
  }
  EXPECT_EQ(rows, 68);
}

TEST(Table, Fap19IsIrisdNotMns) {
  // Xface scales FAP 19 by MNS, a known bug; the standard's unit is IRISD like 20..22.
  for (int n : {19, 20, 21, 22}) EXPECT_EQ(fap::fap_info(n).unit, fap::Unit::IRISD) << n;
}

TEST(Table, GroupsFollowTheStandard) {
  auto group_of = [](int n) {
    if (n <= 2) return 1;
    if (n <= 18) return 2;
    if (n <= 30) return 3;
    if (n <= 38) return 4;
    if (n <= 42) return 5;
    if (n <= 47) return 6;
    if (n <= 50) return 7;
    if (n <= 60) return 8;
    if (n <= 64) return 9;
    return 10;
  };
  for (const auto& f : fap::fap_table()) EXPECT_EQ(f.group, group_of(f.number)) << f.number;
}

TEST(Table, GroupTableHasEachGroupsConsecutiveFaps) {
  // The reference's intra plane: groups start at FAPs 1, 3, 19, 31, 39, 43, 48, 51, 61, 65.
  const int first[] = {1, 3, 19, 31, 39, 43, 48, 51, 61, 65}, size[] = {2, 16, 12, 8, 4, 5, 3, 10, 4, 4};
  ASSERT_EQ(fap::fap_groups().size(), 10u);
  for (int g = 1; g <= fap::kNumGroups; ++g) {
    const fap::FapGroup& x = fap::fap_group(g);
    EXPECT_EQ(&x, &fap::fap_groups()[size_t(g - 1)]);
    EXPECT_EQ(x.number, g);
    EXPECT_EQ(x.first, first[g - 1]) << g;
    EXPECT_EQ(x.last - x.first + 1, size[g - 1]) << g;
    for (int n = x.first; n <= x.last; ++n) EXPECT_EQ(fap::fap_info(n).group, g) << n;
  }
  EXPECT_THROW(fap::fap_group(0), std::out_of_range);
  EXPECT_THROW(fap::fap_group(11), std::out_of_range);
}

TEST(Table, NamedGroupsAreTheOnesTheirNamesSay) {
  EXPECT_STREQ(fap::fap_group(fap::kJawGroup).name, "jaw");
  EXPECT_STREQ(fap::fap_group(fap::kEyesGroup).name, "eyes");
  EXPECT_STREQ(fap::fap_group(fap::kEyebrowsGroup).name, "eyebrows");
  EXPECT_STREQ(fap::fap_group(fap::kTongueGroup).name, "tongue");
  EXPECT_STREQ(fap::fap_group(fap::kEarsGroup).name, "ears");
  const fap::FapGroup& head = fap::fap_group(fap::kHeadGroup);
  EXPECT_STREQ(head.name, "head");
  // The renderer reads the head group as pitch, yaw, roll.
  EXPECT_STREQ(fap::fap_info(head.first).name, "head_pitch");
  EXPECT_STREQ(fap::fap_info(head.first + 1).name, "head_yaw");
  EXPECT_STREQ(fap::fap_info(head.first + 2).name, "head_roll");
  EXPECT_TRUE(head.has(49));
  EXPECT_FALSE(head.has(51));
}

TEST(Table, AxisAndSignMatchTheDirection) {
  // The face frame: x to the face's left, y up, z forward.
  for (const auto& f : fap::fap_table()) {
    SCOPED_TRACE(f.name);
    EXPECT_TRUE(f.sign == 1 || f.sign == -1);
    if (f.axis == fap::Axis::None) continue;
    std::string d = f.direction;
    if (d == "up") EXPECT_TRUE(f.axis == fap::Axis::Y && f.sign == 1);
    else if (d == "down") EXPECT_TRUE(f.axis == fap::Axis::Y && f.sign == -1);
    else if (d == "left") EXPECT_TRUE(f.axis == fap::Axis::X && f.sign == 1);
    else if (d == "right") EXPECT_TRUE(f.axis == fap::Axis::X && f.sign == -1);
    else if (d == "forward") EXPECT_TRUE(f.axis == fap::Axis::Z && f.sign == 1);
    else ADD_FAILURE() << "displacement FAP with direction " << d;
    EXPECT_NE(f.unit, fap::Unit::AU);
    EXPECT_NE(f.unit, fap::Unit::None);
  }
  // Rotations have no axis: the encoder handles them with encode_rotation.
  for (int n : {23, 24, 25, 26, 47, 48, 49, 50}) {
    EXPECT_EQ(fap::fap_info(n).unit, fap::Unit::AU) << n;
    EXPECT_EQ(fap::fap_info(n).axis, fap::Axis::None) << n;
  }
}

namespace {
// The name with its left/right token swapped ("stretch_l_cornerlip" <-> "..._r_..."), "" if none.
std::string swapped(const std::string& name) {
  std::vector<std::string> t;
  std::stringstream ss(name);
  for (std::string w; std::getline(ss, w, '_');) t.push_back(w);
  bool any = false;
  for (auto& w : t) {
    if (w == "l") w = "r", any = true;
    else if (w == "r") w = "l", any = true;
    else if (w == "lm") w = "rm", any = true;
    else if (w == "rm") w = "lm", any = true;
  }
  if (!any) return "";
  std::string r;
  for (auto& w : t) r += (r.empty() ? "" : "_") + w;
  return r;
}
}  // namespace

TEST(Table, MirrorPairsAreSymmetricAndNamedLeftRight) {
  int pairs = 0;
  for (const auto& f : fap::fap_table()) {
    SCOPED_TRACE(f.name);
    std::string other = swapped(f.name);
    if (other.empty()) {
      EXPECT_EQ(f.mirror, 0);
      continue;
    }
    ASSERT_NE(f.mirror, 0) << "no mirror for a left/right FAP";
    const auto& m = fap::fap_info(f.mirror);
    EXPECT_EQ(m.name, other);
    EXPECT_EQ(m.mirror, f.number);
    EXPECT_EQ(m.unit, f.unit);
    EXPECT_EQ(m.bidirectional, f.bidirectional);
    EXPECT_EQ(m.group, f.group);
    EXPECT_EQ(m.axis, f.axis);
    ++pairs;
  }
  EXPECT_EQ(pairs % 2, 0);
  EXPECT_EQ(pairs, 46);  // 23 left/right pairs
}

TEST(Table, InnerOuterLipCounterpartsAreSymmetric) {
  int n_outer = 0;
  for (const auto& f : fap::fap_table()) {
    std::string name = f.name;
    bool outer = name.size() > 2 && name.compare(name.size() - 2, 2, "_o") == 0;
    if (!f.counterpart) {
      EXPECT_FALSE(outer) << name;
      continue;
    }
    const auto& c = fap::fap_info(f.counterpart);
    EXPECT_EQ(c.counterpart, f.number) << name;
    EXPECT_EQ(c.unit, f.unit) << name;
    if (outer) {
      ++n_outer;
      EXPECT_EQ(std::string(c.name) + "_o", name);
    } else {
      EXPECT_EQ(name + "_o", c.name);
    }
  }
  EXPECT_EQ(n_outer, 10);  // FAPs 51..60
}

TEST(Table, FindFapByNameOrNumber) {
  for (const auto& f : fap::fap_table()) {
    EXPECT_EQ(fap::find_fap(f.name), f.number);
    EXPECT_EQ(fap::find_fap(std::to_string(f.number)), f.number);
  }
  EXPECT_EQ(fap::find_fap("open_jaw"), 3);
  EXPECT_EQ(fap::find_fap("pull_r_ear"), 68);
  EXPECT_EQ(fap::find_fap("0"), 0);
  EXPECT_EQ(fap::find_fap("69"), 0);
  EXPECT_EQ(fap::find_fap("-3"), 0);
  EXPECT_EQ(fap::find_fap(""), 0);
  EXPECT_EQ(fap::find_fap("open"), 0);
  EXPECT_EQ(fap::find_fap("Open_Jaw"), 0);
  EXPECT_EQ(fap::find_fap("3x"), 0);
}

TEST(Table, UnitNames) {
  EXPECT_STREQ(fap::unit_name(fap::Unit::IRISD), "IRISD");
  EXPECT_STREQ(fap::unit_name(fap::Unit::ES), "ES");
  EXPECT_STREQ(fap::unit_name(fap::Unit::ENS), "ENS");
  EXPECT_STREQ(fap::unit_name(fap::Unit::MNS), "MNS");
  EXPECT_STREQ(fap::unit_name(fap::Unit::MW), "MW");
  EXPECT_STREQ(fap::unit_name(fap::Unit::AU), "AU");
}

TEST(Table, VisemeAndExpressionNames) {
  EXPECT_STREQ(fap::viseme_name(0), "none");
  EXPECT_STREQ(fap::viseme_name(1), "p_b_m");
  EXPECT_STREQ(fap::viseme_name(14), "U");
  EXPECT_STREQ(fap::viseme_name(15), "");
  EXPECT_STREQ(fap::viseme_name(-1), "");
  EXPECT_STREQ(fap::expression_name(0), "neutral");
  EXPECT_STREQ(fap::expression_name(1), "joy");
  EXPECT_STREQ(fap::expression_name(6), "surprise");
  EXPECT_STREQ(fap::expression_name(7), "");
  for (int v = 0; v < fap::kNumVisemes; ++v) EXPECT_STRNE(fap::viseme_name(v), "") << v;
  for (int e = 0; e < fap::kNumExpressions; ++e) EXPECT_STRNE(fap::expression_name(e), "") << e;
}

TEST(Table, FeaturePointTableCoversEveryFapPointAndTheFapuPoints) {
  std::set<std::string> ids;
  for (const auto& p : fap::feature_point_table()) EXPECT_TRUE(ids.insert(p.id).second) << "duplicate " << p.id;
  for (const auto& f : fap::fap_table()) {
    std::stringstream ss(f.feature_point);
    for (std::string id; std::getline(ss, id, ',');) EXPECT_TRUE(ids.count(id)) << f.name << " moves unknown point " << id;
  }
  for (const char* id : {"3.1", "3.3", "3.5", "3.6", "9.15", "2.2", "8.3", "8.4"}) EXPECT_TRUE(ids.count(id)) << id;
}
