// FAP 1 (viseme) and FAP 2 (expression) as low-level FAPs, from spec/recipes.tsv.
#include <algorithm>
#include <charconv>
#include <string_view>

#include "fap/fap.h"

namespace fap {
namespace {

struct Row {
  const char *kind, *number, *name, *fap, *value;
};
constexpr Row kRows[] = {
#include "recipes.inc"
};

int to_int(std::string_view s) {
  int v = 0;
  std::from_chars(s.data(), s.data() + s.size(), v);
  return v;
}

struct Recipes {
  LowLevel visemes[kNumVisemes]{};
  LowLevel expressions[kNumExpressions]{};
  LowLevel none{};
  Recipes() {
    for (const Row& r : kRows) {
      int n = to_int(r.number), fap = to_int(r.fap);
      bool viseme = std::string_view(r.kind) == "viseme";
      if (fap < 3 || fap > kNumFaps || n < 0 || n >= (viseme ? kNumVisemes : kNumExpressions)) continue;  // checked by tests
      (viseme ? visemes[n] : expressions[n])[size_t(fap - 1)] = to_int(r.value);
    }
  }
};

const Recipes& recipes() {
  static const Recipes r;
  return r;
}

}  // namespace

const LowLevel& viseme_recipe(int v) {
  return v >= 0 && v < kNumVisemes ? recipes().visemes[v] : recipes().none;
}
const LowLevel& expression_recipe(int e) {
  return e >= 0 && e < kNumExpressions ? recipes().expressions[e] : recipes().none;
}

LowLevel high_level_contribution(const Frame& f) {
  LowLevel out{};
  auto add = [&](const LowLevel& r, double w) {
    if (w == 0) return;
    for (int i = 2; i < kNumFaps; ++i) out[size_t(i)] += r[size_t(i)] * w;
  };
  const double blend = std::clamp(f.viseme.blend, 0, 63) / 63.0;
  add(viseme_recipe(f.viseme.select1), blend);
  add(viseme_recipe(f.viseme.select2), 1.0 - blend);
  add(expression_recipe(f.expression.select1), std::clamp(f.expression.intensity1, 0, 63) / 63.0);
  add(expression_recipe(f.expression.select2), std::clamp(f.expression.intensity2, 0, 63) / 63.0);
  return out;
}

Frame expand_high_level(const Frame& resolved) {
  Frame out = resolved;
  LowLevel c = high_level_contribution(resolved);
  for (int i = 2; i < kNumFaps; ++i)
    if (c[size_t(i)] != 0) {
      out.v[size_t(i)] += c[size_t(i)];
      out.mask.set(size_t(i));
    }
  return out;
}

}  // namespace fap
