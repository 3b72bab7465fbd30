// FBA bits: the bit writer and reader, and the frame rate's code (spec/fba-format.md).
#include <cerrno>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>

#include "fap/fba_internal.h"

namespace fap::fba {
namespace {
constexpr size_t kWindow = 1 << 16;
constexpr size_t kKeepBehind = 64;  // bytes kept before the position for rewinds
}  // namespace

RateCode rate_code(Rational r) {
  const double v = r.value();
  if (!(v >= 1.0 / 16 && v < 256)) throw std::invalid_argument("the frame rate " + format_rate(r) + " has no FBA code (1/16..255 15/16)");
  RateCode c;
  auto try_exact = [&](long double sixteenths, int offset) {
    long double n = std::nearbyint(sixteenths);
    if (std::fabs(n - sixteenths) > 1e-9L * sixteenths || n < 1 || n > 255 * 16 + 15) return false;
    c = {int(n) / 16, int(n) % 16, offset, true};
    return true;
  };
  const long double x = 16.0L * (long double)r.num / (long double)r.den;
  if (try_exact(x, 0) || try_exact(x * 1001 / 1000, 1)) return c;
  int n = std::max(1, int(std::lround(double(x))));
  return {n / 16, n % 16, 0, false};
}

Rational rate_of(const RateCode& c) {
  int64_t num = int64_t(c.frame_rate) * 16 + c.seconds, den = 16;
  if (c.offset) {
    num *= 1000;
    den *= 1001;
  }
  int64_t g = std::gcd(num, den);
  return g ? Rational{num / g, den / g} : Rational{0, 1};
}

void BitWriter::stuff_to_byte() {
  put_bit(0);
  put(0xFF, (8 - nacc_) & 7);
}

void BitWriter::drain() {
  if (!out_ || buf_.empty()) return;
  if (std::fwrite(buf_.data(), 1, buf_.size(), out_) != buf_.size())
    throw std::runtime_error(std::string("write failed: ") + std::strerror(errno));
  written_ += buf_.size();
  buf_.clear();
}

BitReader::BitReader(const uint8_t* data, size_t size) : data_(data), eof_(true), avail_end_(uint64_t(size) * 8) {}

BitReader::BitReader(std::FILE* in) : data_(nullptr), in_(in) { window_.reserve(kWindow + kKeepBehind); }

bool BitReader::refill() {
  if (eof_) return pos_ < avail_end_;
  while (pos_ >= avail_end_ && !eof_) {
    // Keep a few bytes behind the position (rewinds), drop the rest, read on.
    uint64_t keep_from = (pos_ >> 3) > kKeepBehind ? (pos_ >> 3) - kKeepBehind : 0;
    if (keep_from < base_) keep_from = base_;
    size_t drop = size_t(keep_from - base_);
    if (drop > window_.size()) drop = window_.size();
    window_.erase(window_.begin(), window_.begin() + std::ptrdiff_t(drop));
    base_ += drop;
    size_t old = window_.size();
    window_.resize(old + kWindow);
    size_t got = std::fread(window_.data() + old, 1, kWindow, in_);
    window_.resize(old + got);
    if (got < kWindow) eof_ = true;
    data_ = window_.data();
    avail_end_ = (base_ + window_.size()) * 8;
    if (got == 0 && pos_ >= avail_end_) return false;
  }
  return pos_ < avail_end_;
}

uint32_t BitReader::get(int nbits) {
  uint32_t v = 0;
  for (int i = 0; i < nbits; ++i) v = (v << 1) | uint32_t(bit());
  return v;
}

uint32_t BitReader::peek(int nbits, uint64_t at) {
  uint64_t saved = pos_;
  pos_ = at;
  uint32_t v = get(nbits);
  pos_ = saved;
  return v;
}

void BitReader::seek(uint64_t p) {
  if (p < base_ * 8) throw std::logic_error("BitReader: rewind beyond the window");
  pos_ = p;
}

bool BitReader::at_end() { return pos_ >= avail_end_ && !refill(); }

}  // namespace fap::fba
