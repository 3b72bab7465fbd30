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

// How the 16-bit registers shift after a symbol, as H.263 Annex E's loop does one bit at a
// time: first the leading bits low and high share, then the underflow shifts while low is
// 01... and high 10... (low >= Q1, high < Q3). Counted, not looped: the loop's branches
// are unpredictable.
struct Shifts {
  int leading, underflow;
};
Shifts shifts(uint32_t low, uint32_t high) {
  const int k = std::countl_zero(uint16_t(low ^ high));
  const uint32_t l = (low << k) & 0xFFFF, h = (high << k) & 0xFFFF;
  // The underflow positions: from bit 14 down, low 1 and high 0 (bit 15 differs after the
  // leading shifts; the bits shifted in, low 0 and high 1, end the run).
  return {k, std::countl_one(uint32_t((l & ~h & 0x7FFF) << 17))};
}
// A register after the shifts, bits coming in at the bottom: each underflow shift takes Q1
// away and doubles, which is the same as flipping bit 15 once at the end.
uint32_t shift(uint32_t r, Shifts s, uint32_t in) {
  const int n = s.leading + s.underflow;
  const uint32_t shifted = ((r << n) | (in & ((1u << n) - 1))) & 0xFFFF;
  return s.underflow > 0 ? shifted ^ 0x8000 : shifted;
}
}  // namespace

Model::Model(int n, bool adaptive) : n_(n), adaptive_(adaptive) {
  if (n < 1 || n > kMaxTotal)
    throw std::invalid_argument("a model of " + std::to_string(n) + " symbols (must be 1.." +
                                std::to_string(kMaxTotal) + ")");
  if (adaptive) set(std::vector<int>(size_t(n), 1));
  set_inverse();
}

void Model::set(const std::vector<int>& f) {
  const size_t blocks = size_t(n_ >> kBlockBits) + 1;
  in_block_.assign(blocks * kBlock, 0);
  above_.assign(std::max<size_t>(blocks, kMaskedBlocks), 0);  // blocks past n stay 0
  int sum = 0;
  for (int i = n_ - 1; i >= 0; --i) {
    if ((i & (kBlock - 1)) == kBlock - 1) above_[size_t(i >> kBlockBits)] = sum;
    sum += f[size_t(i)];
    in_block_[size_t(i)] = sum - above_[size_t(i >> kBlockBits)];
  }
}

// Every count halved, each kept at least 1: f = (f + 1) / 2.
void Model::halve() {
  std::vector<int> f(static_cast<size_t>(n_));
  for (int i = 0; i < n_; ++i) f[size_t(i)] = (cum(i) - cum(i + 1) + 1) / 2;
  set(f);
}

int Model::find(int target) const {
  if (target < 0 || target >= total()) throw std::runtime_error("arithmetic decoder out of its interval");
  if (!adaptive_) return n_ - 1 - target;
  // The symbol is the number of i >= 1 with cum(i) > target (cum falls as i grows): its
  // block is the number of blocks with more than target above them (counted without
  // branches in small models, by bisection in large ones), then it is counted within the
  // block without branches (vectorised).
  int block = 0;
  if (above_.size() == kMaskedBlocks) {
    for (int b = 0; b < kMaskedBlocks; ++b) block += above_[size_t(b)] > target;
  } else {
    block = int(std::partition_point(above_.begin(), above_.end(), [&](int a) { return a > target; }) - above_.begin());
  }
  const int* c = in_block_.data() + block * kBlock;
  const int rest = target - above_[size_t(block)];
  int s = block * kBlock;
  for (int i = 1; i < kBlock; ++i) s += c[i] > rest;
  return s;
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

// nbits (1..32) of v, most significant first, as out() would write them one at a time:
// in one piece when no run of 22 0s can complete inside them (a run inside takes 22 bits).
void ArithEncoder::out_bits(uint32_t v, int nbits) {
  const int leading = nbits - std::bit_width(v);
  if (nbits < kStuffAfterZeros && zeros_ + leading < kStuffAfterZeros) {
    w_.put(v, nbits);
    zeros_ = v ? std::countr_zero(v) : zeros_ + nbits;
    return;
  }
  for (int i = nbits - 1; i >= 0; --i) out(int(v >> i) & 1);
}

// The k (1..16) leading bits low and high share; the pending opposite bits follow the first.
void ArithEncoder::emit(uint32_t bits, int k) {
  const uint32_t b = bits >> (k - 1), rest = bits & ((1u << (k - 1)) - 1);
  if (opposite_ + k <= 32) {
    const int n = int(opposite_);
    const uint32_t opposite = b ? 0 : uint32_t((uint64_t(1) << n) - 1);
    out_bits((uint32_t(uint64_t(b) << (n + k - 1))) | (opposite << (k - 1)) | rest, n + k);
  } else {
    out(int(b));
    for (; opposite_ > 0; --opposite_) out(!b);
    if (k > 1) out_bits(rest, k - 1);
  }
  opposite_ = 0;
}

void ArithEncoder::encode(Model& m, int s) {
  if (s < 0 || s >= m.size()) throw std::logic_error("ArithEncoder: symbol outside its model");
  // The registers in locals: the bit writer's char stores could alias the members.
  uint32_t low = low_, high = high_;
  const uint32_t length = high - low + 1;
  high = low - 1 + m.divide(length * uint32_t(m.cum(s)));
  low += m.divide(length * uint32_t(m.cum(s + 1)));
  // As the decoder: the shared leading bits leave together (the first carries the pending
  // opposite bits), then the underflow shifts are counted.
  const Shifts sh = shifts(low, high);
  if (sh.leading > 0) emit(low >> (16 - sh.leading), sh.leading);
  opposite_ += sh.underflow;
  low_ = shift(low, sh, 0);
  high_ = shift(high, sh, 0xFFFF);
  m.update(s);
}

void ArithEncoder::flush() {
  ++opposite_;
  emit(low_ < kQ1 ? 0 : 1, 1);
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

// k (1..16) coded bits as next() reads them, one at a time: next_bits() takes them in one
// piece when the data at hand holds them and no stuffing bit can be among them.
uint32_t ArithDecoder::next_bits_slowly(int k) {
  uint32_t v = 0;
  for (int i = 0; i < k; ++i) v = (v << 1) | uint32_t(next());
  return v;
}

int ArithDecoder::decode(Model& m) {
  const uint32_t low = low_, high = high_, code = code_;
  const uint32_t length = high - low + 1, total = uint32_t(m.total());
  const int s = m.find(int(((code - low + 1) * total - 1) / length));
  const uint32_t new_high = low - 1 + m.divide(length * uint32_t(m.cum(s)));
  const uint32_t new_low = low + m.divide(length * uint32_t(m.cum(s + 1)));
  const Shifts sh = shifts(new_low, new_high);
  const int n = sh.leading + sh.underflow;
  low_ = shift(new_low, sh, 0);
  high_ = shift(new_high, sh, 0xFFFF);
  code_ = shift(code, sh, n > 0 ? next_bits(n) : 0);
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
