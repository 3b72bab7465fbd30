// The syntax-based adaptive arithmetic coder of the FBA bitstream, after H.263 Annex E:
// 16-bit registers, cumulative frequencies counted from the top, and a 1 stuffed after 22
// coded 0s so that coded data never imitates a start code (spec/fba-format.md).
#include <algorithm>
#include <bit>
#include <stdexcept>
#include <string>

#include "fap/fba_internal.h"

namespace fap::fba {
namespace {
constexpr uint32_t kQ1 = 16384, kQ2 = 32768, kQ3 = 49152;
constexpr int kReadAhead = 14;  // bits the decoder holds beyond the segment's end
}  // namespace

Model::Model(int n, bool adaptive) : n_(n), adaptive_(adaptive) {
  if (n < 1 || n > kMaxTotal)
    throw std::invalid_argument("a model of " + std::to_string(n) + " symbols (must be 1.." +
                                std::to_string(kMaxTotal) + ")");
  cum_.resize(size_t(n) + 1);
  for (int i = 0; i <= n; ++i) cum_[size_t(i)] = n - i;
}

void Model::update(int symbol) {
  if (!adaptive_) return;
  for (int i = 0; i <= symbol; ++i) cum_[size_t(i)] += kIncrement;
  if (cum_[0] < kMaxTotal) return;
  // Halve every count, keeping each at least 1: f = (f + 1) / 2.
  int above = 0;
  for (int i = n_ - 1; i >= 0; --i) {
    int f = cum_[size_t(i)] - cum_[size_t(i) + 1];
    cum_[size_t(i) + 1] = above;
    above += (f + 1) / 2;
  }
  cum_[0] = above;
}

int Model::find(int target) const {
  if (target < 0 || target >= cum_[0]) throw std::runtime_error("arithmetic decoder out of its interval");
  if (!adaptive_) return n_ - 1 - target;
  // The symbol is the number of i >= 1 with cum[i] > target: counted without branches in
  // small models (vectorised), by bisection in large ones.
  if (n_ <= 64) {
    int s = 0;
    for (int i = 1; i <= n_; ++i) s += cum_[size_t(i)] > target;
    return s;
  }
  auto i = std::lower_bound(cum_.begin() + 1, cum_.end(), target, [](int c, int t) { return c > t; });
  return int(i - cum_.begin()) - 1;
}

void ArithEncoder::out(int b) {
  w_.put_bit(b);
  zeros_ = (zeros_ + 1) & (b - 1);  // without a branch: the bits are unpredictable
  if (zeros_ == kStuffAfterZeros) {
    w_.put_bit(1);
    zeros_ = 0;
    ++stuffed_;
  }
}

void ArithEncoder::follow(int b) {
  out(b);
  for (; opposite_ > 0; --opposite_) out(!b);
}

void ArithEncoder::encode(Model& m, int s) {
  if (s < 0 || s >= m.size()) throw std::logic_error("ArithEncoder: symbol outside its model");
  const uint32_t length = high_ - low_ + 1, total = uint32_t(m.total());
  high_ = low_ - 1 + length * uint32_t(m.cum(s)) / total;
  low_ += length * uint32_t(m.cum(s + 1)) / total;
  // As the decoder: the shared leading bits leave together (the first carries the pending
  // opposite bits), then the underflow shifts.
  const int k = std::countl_zero(uint16_t(low_ ^ high_));
  if (k > 0) {
    follow(int(low_ >> 15) & 1);
    for (int i = 1; i < k; ++i) out(int(low_ >> (15 - i)) & 1);
    low_ = (low_ << k) & 0xFFFF;
    high_ = ((high_ << k) | ((1u << k) - 1)) & 0xFFFF;
  }
  while (low_ >= kQ1 && high_ < kQ3) {
    ++opposite_;
    low_ = 2 * (low_ - kQ1);
    high_ = 2 * (high_ - kQ1) + 1;
  }
  m.update(s);
}

void ArithEncoder::flush() {
  ++opposite_;
  follow(low_ < kQ1 ? 0 : 1);
}

ArithDecoder::ArithDecoder(BitReader& r) : r_(r) {
  for (int i = 0; i < 16; ++i) code_ = 2 * code_ + uint32_t(next());
}

int ArithDecoder::next() {
  int b = r_.bit();
  zeros_ = (zeros_ + 1) & (b - 1);  // without a branch: the bits are unpredictable
  if (zeros_ == kStuffAfterZeros) {
    if (r_.bit() == 0 && bad_stuffing_ == UINT64_MAX) bad_stuffing_ = r_.pos() - 1;
    last_stuffing_ = r_.pos();
    zeros_ = 0;
    ++stuffed_;
  }
  return b;
}

int ArithDecoder::decode(Model& m) {
  const uint32_t length = high_ - low_ + 1, total = uint32_t(m.total());
  const int s = m.find(int(((code_ - low_ + 1) * total - 1) / length));
  high_ = low_ - 1 + length * uint32_t(m.cum(s)) / total;
  low_ += length * uint32_t(m.cum(s + 1)) / total;
  // The leading bits low and high share leave together (the loop of H.263 Annex E one
  // shift at a time, without its unpredictable branches); then the underflow shifts.
  const int k = std::countl_zero(uint16_t(low_ ^ high_));
  if (k > 0) {
    low_ = (low_ << k) & 0xFFFF;
    high_ = ((high_ << k) | ((1u << k) - 1)) & 0xFFFF;
    for (int i = 0; i < k; ++i) code_ = (code_ << 1) | uint32_t(next());
    code_ &= 0xFFFF;
  }
  while (low_ >= kQ1 && high_ < kQ3) {
    low_ = 2 * (low_ - kQ1);
    high_ = 2 * (high_ - kQ1) + 1;
    code_ = 2 * (code_ - kQ1) + uint32_t(next());
  }
  m.update(s);
  return s;
}

uint64_t ArithDecoder::finish() {
  // The segment ends 14 coded bits back. A stuffing bit among those (at most one: a run
  // takes 22 bits) moves the end one more bit back; one right after the segment's last
  // coded bit belongs to the segment.
  uint64_t end = r_.pos() - kReadAhead;
  if (last_stuffing_ > 0 && last_stuffing_ - 1 >= end) --end;
  r_.seek(end);
  return bad_stuffing_ < end ? bad_stuffing_ : UINT64_MAX;
}

}  // namespace fap::fba
