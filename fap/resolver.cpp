// Masked-out FAPs resolved by policy (spec/fap-format.md, "Policies").
#include "fap/fap.h"

namespace fap {

Frame Resolver::resolve(const Frame& in) {
  Frame out = in;
  for (int i = 2; i < kNumFaps; ++i) {
    if (in.mask[size_t(i)]) {
      known_.set(size_t(i));
      continue;
    }
    double v = policy_ == Policy::Zero ? 0.0 : last_.v[size_t(i)];
    if (policy_ == Policy::Interpolate) {
      // Symmetric partner first (left/right), then the inner/outer lip counterpart.
      const FapInfo& f = fap_table()[size_t(i)];
      if (f.mirror && in.mask[size_t(f.mirror - 1)]) {
        v = in.v[size_t(f.mirror - 1)];
        known_.set(size_t(i));
      } else if (f.counterpart && in.mask[size_t(f.counterpart - 1)]) {
        v = in.v[size_t(f.counterpart - 1)];
        known_.set(size_t(i));
      }
    }
    out.v[size_t(i)] = v;
  }
  if (!in.mask[0]) out.viseme = policy_ == Policy::Zero ? Viseme{} : last_.viseme;
  if (!in.mask[1]) out.expression = policy_ == Policy::Zero ? Expression{} : last_.expression;
  if (in.mask[0]) known_.set(0);
  if (in.mask[1]) known_.set(1);
  last_ = out;
  return out;
}

}  // namespace fap
