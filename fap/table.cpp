// The FAP, feature-point, viseme and expression tables, generated from spec/*.tsv.
#include <array>
#include <charconv>
#include <iterator>
#include <stdexcept>
#include <cstdlib>
#include <string>
#include <vector>

#include "fap/fap.h"

namespace fap {
namespace {

constexpr FapInfo kFaps[kNumFaps] = {
#include "fap_table.inc"
};

struct GroupRow {
  const char *number, *name, *description;
};
constexpr GroupRow kGroupRows[] = {
#include "fap_groups.inc"
};
static_assert(std::size(kGroupRows) == kNumGroups, "spec/fap-groups.tsv: expected 10 groups");

// Each group's name and FAP range, the range from the FAP table's group column.
struct Groups {
  std::array<FapGroup, kNumGroups> g;
  Groups() {
    for (int i = 0; i < kNumGroups; ++i) {
      if (std::atoi(kGroupRows[i].number) != i + 1) throw std::logic_error("spec/fap-groups.tsv: groups out of order");
      g[size_t(i)] = {i + 1, kGroupRows[i].name, kGroupRows[i].description, 0, -1};
    }
    for (const FapInfo& f : kFaps) {
      FapGroup& x = g[size_t(f.group - 1)];
      if (x.first == 0) x.first = f.number;
      if (f.number != x.last + 1 && x.last >= 0) throw std::logic_error("spec/faps.tsv: a group's FAPs are not consecutive");
      x.last = f.number;
    }
  }
};
const Groups& groups() {
  static const Groups table;
  return table;
}

struct NameRow {
  const char *kind, *number, *name, *description;
};
constexpr NameRow kNames[] = {
#include "visemes_expressions.inc"
};

constexpr FeaturePointInfo kFeaturePoints[] = {
#include "feature_points.inc"
};

struct InfluenceRow {
  const char *fap, *feature_point, *weight;
};
constexpr InfluenceRow kInfluenceRows[] = {
#include "fap_influence.inc"
};

// Per FAP: its own point, then the table's extra points (built once).
struct Influences {
  std::vector<Influence> per_fap[kNumFaps + 1];
  Influences() {
    for (const FapInfo& f : kFaps)
      if (*f.feature_point && f.axis != Axis::None) per_fap[f.number].push_back({f.feature_point, 1.0});
    for (const InfluenceRow& r : kInfluenceRows) {
      int n = std::atoi(r.fap);
      if (n >= 1 && n <= kNumFaps) per_fap[n].push_back({r.feature_point, std::atof(r.weight)});
    }
  }
};

const char* find_name(std::string_view kind, int n) {
  for (const NameRow& r : kNames)
    if (kind == r.kind && std::to_string(n) == r.number) return r.name;
  return "";
}

}  // namespace

std::span<const FapInfo, kNumFaps> fap_table() { return std::span<const FapInfo, kNumFaps>(kFaps); }

const FapInfo& fap_info(int number) {
  if (number < 1 || number > kNumFaps) throw std::out_of_range("FAP number " + std::to_string(number) + " is not in 1..68");
  return kFaps[number - 1];
}

int find_fap(std::string_view s) {
  int n = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), n);
  if (ec == std::errc() && end == s.data() + s.size()) return (n >= 1 && n <= kNumFaps) ? n : 0;
  for (const FapInfo& f : kFaps)
    if (s == f.name) return f.number;
  return 0;
}

const char* unit_name(Unit u) {
  switch (u) {
    case Unit::IRISD: return "IRISD";
    case Unit::ES: return "ES";
    case Unit::ENS: return "ENS";
    case Unit::MNS: return "MNS";
    case Unit::MW: return "MW";
    case Unit::AU: return "AU";
    case Unit::None: break;
  }
  return "-";
}

std::span<const FapGroup, kNumGroups> fap_groups() { return groups().g; }

const FapGroup& fap_group(int number) {
  if (number < 1 || number > kNumGroups)
    throw std::out_of_range("FAP group " + std::to_string(number) + " is not in 1..10");
  return groups().g[size_t(number - 1)];
}

std::span<const Influence> fap_influences(int number) {
  static const Influences table;
  if (number < 1 || number > kNumFaps) return {};
  return table.per_fap[number];
}

const char* viseme_name(int v) { return find_name("viseme", v); }
const char* expression_name(int e) { return find_name("expression", e); }

std::span<const FeaturePointInfo> feature_point_table() { return kFeaturePoints; }

}  // namespace fap
