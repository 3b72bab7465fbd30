// Frame-rate conversion (fap.h: Resampler), streaming: at most two input frames are held.
#include <cmath>

#include "fap/fap.h"

namespace fap {
namespace {

// Linear interpolation between resolved frames a and b (t in [0,1]); FAP 1/2 are categorical
// and come from the nearer frame.
Frame blend(const Frame& a, const Frame& b, double t) {
  Frame o = t < 0.5 ? a : b;
  o.mask = a.mask | b.mask;
  for (int i = 2; i < kNumFaps; ++i) o.v[size_t(i)] = a.v[size_t(i)] * (1 - t) + b.v[size_t(i)] * t;
  return o;
}

}  // namespace

Resampler::Resampler(Rational in, Rational out, int64_t in_frames)
    : in_(in.value()),
      out_(out.value()),
      total_(in_frames > 0 ? int64_t(std::floor(double(in_frames - 1) * out_ / in_ + 1e-9)) + 1 : 0) {}

const std::vector<Frame>& Resampler::push(const Frame& resolved) {
  ready_.clear();
  prev_ = cur_;
  cur_ = resolved;
  ++index_;
  const double i = double(index_);
  for (; next_ < total_; ++next_) {
    const double pos = double(next_) * in_ / out_;  // in input frames
    if (pos > i) break;
    ready_.push_back(pos == i || index_ == 0 ? cur_ : blend(prev_, cur_, pos - (i - 1)));
  }
  return ready_;
}

const std::vector<Frame>& Resampler::finish() {
  ready_.clear();
  if (index_ >= 0)
    for (; next_ < total_; ++next_) ready_.push_back(cur_);
  return ready_;
}

}  // namespace fap
