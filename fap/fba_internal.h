// The FBA bitstream's building blocks, shared by fba_encoder.cpp and fba_decoder.cpp:
// bits, the syntax-based arithmetic coder and its models, and the syntax tables
// (spec/fba-format.md). Internal to the fap library.
#pragma once

#include <array>
#include <bit>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "fap/fap.h"

namespace fap::fba {

constexpr uint32_t kFaceObjectStart = 0x000001BA, kPlaneStart = 0x000001BB, kSequenceEnd = 0x000001B1;
constexpr uint32_t kOldFaceObjectStart = 0x00000101, kOldPlaneStart = 0x00000103;

// The ten FAP groups: first FAP and size.
constexpr int kGroups = 10;
constexpr std::array<int, kGroups> kGroupFirst{1, 3, 19, 31, 39, 43, 48, 51, 61, 65};
constexpr std::array<int, kGroups> kGroupSize{2, 16, 12, 8, 4, 5, 3, 10, 4, 4};

constexpr int kStuffAfterZeros = 22;  // a 1 follows this many arithmetic-coded 0s
constexpr int kMaxTotal = 16383;      // the largest total frequency of a model
constexpr int kIncrement = 32;        // what an adaptive model adds to a coded symbol's count
constexpr int kSkipLimit = 1 << 30;   // skip_frames beyond this is refused

// Quantisation (spec/fba-format.md, "Quantisation"): the nearest level, halves away from 0.
// Inline, and truncation in place of floor (the same for a positive number), because the
// encoder quantises every value twice.
inline int64_t quantise(double x, int step) {
  const double a = x < 0 ? -x : x;
  if (a <= step / 2.0) return 0;
  const int64_t level = int64_t(a / step + 0.5);
  return x < 0 ? -level : level;
}
inline int step_of(int fap, int fap_quant) { return fap_quant == 0 ? 1 : fap_info(fap).quant_step * fap_quant; }
// The level range a 5-bit range code gives; default_levels the table's default.
inline int range_levels(int code, int fap_quant) { return fap_quant == 0 ? code * 60 : code * 60 / fap_quant; }
inline int default_levels(int table_max, int fap_quant) { return fap_quant == 0 ? table_max : table_max / fap_quant; }
// The largest level of FAP 1's blend and FAP 2's intensities (the public decoder's size).
inline int intensity_levels(int fap_quant) { return fap_quant == 0 ? 63 : (63 + fap_quant / 2) / fap_quant; }

// The frame rate's fields: frame_rate + seconds / 16, times 1000 / 1001 with the offset.
struct RateCode {
  int frame_rate = 25, seconds = 0, offset = 0;
  bool exact = true;  // false: the nearest code to a rate that has none
};
RateCode rate_code(Rational r);  // throws std::invalid_argument outside 1/16..255 15/16
Rational rate_of(const RateCode& c);  // reduced; {0, 1} for a zero code

// ---- bits --------------------------------------------------------------------------

// Appends bits most significant first; hands whole bytes to a FILE (when given) as it goes.
class BitWriter {
 public:
  explicit BitWriter(std::FILE* out = nullptr) : out_(out) {}
  void put(uint32_t value, int nbits) {  // nbits 0..32
    if (nbits == 0) return;
    acc_ = (acc_ << nbits) | (value & (~0ull >> (64 - nbits)));
    nacc_ += nbits;
    while (nacc_ >= 8) flush_byte();
  }
  void put_bit(int b) { put(uint32_t(b & 1), 1); }
  int64_t bits() const { return int64_t(written_ + buf_.size()) * 8 + nacc_; }
  // Stuffing to the byte boundary (a 0, then 1s; a whole 0x7F when already aligned).
  void stuff_to_byte();
  void drain();  // writes whole bytes to the FILE; throws std::runtime_error on failure
  std::string& bytes() { return buf_; }  // the buffered whole bytes (memory mode)

 private:
  void flush_byte() {
    nacc_ -= 8;
    buf_ += char(uint8_t(acc_ >> nacc_));
  }
  std::FILE* out_;
  std::string buf_;
  uint64_t written_ = 0;  // bytes already given to the FILE
  uint64_t acc_ = 0;      // the last nacc_ bits (fewer than 8 between calls) are pending
  int nacc_ = 0;
};

// Reads bits from memory or a FILE through a bounded window, with short rewinds.
// Reading past the end yields 0s and is remembered (past_end()).
class BitReader {
 public:
  BitReader(const uint8_t* data, size_t size);  // memory (must outlive the reader)
  explicit BitReader(std::FILE* in);             // streamed through a 64 KiB window
  int bit() {
    if (pos_ >= avail_end_ && !refill()) {
      ++pos_;
      return 0;
    }
    const uint64_t i = (pos_ >> 3) - base_;
    int b = (data_[i] >> (7 - (pos_ & 7))) & 1;
    ++pos_;
    return b;
  }
  uint32_t get(int nbits);            // nbits 0..32
  // The next nbits (1..24) without consuming them, when the data at hand holds 32 bits.
  bool peek_here(int nbits, uint32_t& v) const {
    if (pos_ + 32 > avail_end_) return false;
    const uint8_t* p = data_ + ((pos_ >> 3) - base_);
    const uint32_t x = uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3];
    v = (x << (pos_ & 7)) >> (32 - nbits);
    return true;
  }
  void skip(int nbits) { pos_ += uint64_t(nbits); }  // after peek_here
  uint32_t peek(int nbits, uint64_t at);  // bits at an absolute position (not consumed)
  uint64_t pos() const { return pos_; }
  void seek(uint64_t p);  // back by at most a few bytes, or forward
  // Bits before pos() have been read, so reading past the end has been seen when true.
  bool past_end() const { return pos_ > avail_end_; }
  bool at_end();  // no bit at pos()

 private:
  bool refill();  // makes bits at pos_ available; false at the end of the data
  const uint8_t* data_;
  std::vector<uint8_t> window_;
  std::FILE* in_ = nullptr;
  bool eof_ = false;
  uint64_t base_ = 0;       // absolute byte offset of data_[0]
  uint64_t avail_end_ = 0;  // absolute bit position just after the available data
  uint64_t pos_ = 0;
};

// ---- the arithmetic coder ------------------------------------------------------------

// A frequency model over symbols 0..n-1, as H.263 Annex E defines it: cum(0) is the total,
// cum(i) the frequency of the symbols from i on, cum(n) = 0. A uniform model is its size
// alone (cum(i) = n - i), so that the intra planes' models cost nothing to make. An
// adaptive one keeps cum(i) in two parts, within i's block of 16 symbols and above the
// block, so that counting a symbol adds to at most 16 + n / 16 entries, not to all below it.
class Model {
 public:
  Model() = default;
  Model(int n, bool adaptive);  // throws std::invalid_argument unless 1 <= n <= kMaxTotal
  int size() const { return n_; }
  bool uniform() const { return !adaptive_; }
  int total() const { return cum(0); }
  int cum(int i) const { return adaptive_ ? in_block_[size_t(i)] + above_[size_t(i >> kBlockBits)] : n_ - i; }
  // x / total() for x = length * cum (below 2^30, a quotient of at most 2^16) by a
  // multiplication: the coder's divisions are on its critical path, and with a total below
  // 2^14, floor(2^44 / total) + 1 is exact for every such x and the product fits 64 bits.
  uint32_t divide(uint32_t x) const { return uint32_t((uint64_t(x) * inverse_) >> 44); }
  void update(int symbol) {  // adaptive models count the symbol, halving at kMaxTotal
    if (!adaptive_) return;
    // Masked adds over the whole block, and over every block in small models: loops of a
    // fixed length vectorise and their ends are predicted. Locals, as stores to int could
    // alias the members.
    const int block = symbol >> kBlockBits, in = symbol & (kBlock - 1);
    int* c = in_block_.data() + (block << kBlockBits);
    for (int i = 0; i < kBlock; ++i) c[i] += i <= in ? kIncrement : 0;
    int* above = above_.data();
    const int blocks = int(above_.size());
    if (blocks <= kMaskedBlocks) {
      for (int b = 0; b < kMaskedBlocks; ++b) above[b] += b < block ? kIncrement : 0;
    } else {
      for (int b = 0; b < block; ++b) above[b] += kIncrement;
    }
    if (total() >= kMaxTotal) halve();
    set_inverse();
  }
  int find(int target) const;  // the symbol whose interval holds target

 private:
  static constexpr int kBlockBits = 4, kBlock = 1 << kBlockBits, kMaskedBlocks = 16;
  void halve();
  // floor(2^44 / total) + 1, by a floating-point division (the integer divider is the
  // decoder's): it is exact, as the error is below 1 / total and 2^44 / total is an integer
  // only for a power of 2, which divides exactly.
  void set_inverse() { inverse_ = uint64_t(0x1p44 / double(total())) + 1; }
  void set(const std::vector<int>& frequencies);
  int n_ = 0;
  bool adaptive_ = false;
  uint64_t inverse_ = 0;
  // Adaptive models: in_block_[i], the frequency of i..the end of its block (0 past n);
  // above_[b], that of the symbols after block b.
  std::vector<int> in_block_, above_;
};

class ArithEncoder {
 public:
  explicit ArithEncoder(BitWriter& w) : w_(w) {}
  void encode(Model& m, int symbol);  // symbol in 0..m.size()-1
  void flush();                       // ends the segment
  int64_t stuffed() const { return stuffed_; }

 private:
  void out(int b);
  void out_bits(uint32_t v, int nbits);
  void emit(uint32_t bits, int k);
  BitWriter& w_;
  uint32_t low_ = 0, high_ = 65535;
  int64_t opposite_ = 0;
  int zeros_ = 0;
  int64_t stuffed_ = 0;
};

// Throws on the errors it finds (std::runtime_error with the bit offset in the message is
// turned into ParseError by the decoder).
class ArithDecoder {
 public:
  explicit ArithDecoder(BitReader& r);  // primes 16 bits
  int decode(Model& m);
  // Ends the segment: gives back the bits read ahead. Returns the first position of a
  // stuffing bit that was 0 within the segment, or UINT64_MAX when there is none.
  uint64_t finish();
  int64_t stuffed() const { return stuffed_; }

 private:
  int next();
  uint32_t next_bits(int k) {
    uint32_t v;
    if (r_.peek_here(k, v) && zeros_ + k - std::bit_width(v) < kStuffAfterZeros) {
      r_.skip(k);
      zeros_ = v ? std::countr_zero(v) : zeros_ + k;
      return v;
    }
    return next_bits_slowly(k);
  }
  uint32_t next_bits_slowly(int k);
  BitReader& r_;
  uint32_t low_ = 0, high_ = 65535, code_ = 0;
  int zeros_ = 0;
  uint64_t last_stuffing_ = 0;  // position of the last stuffing bit + 1; 0: none
  uint64_t bad_stuffing_ = UINT64_MAX;
  int64_t stuffed_ = 0;
};

}  // namespace fap::fba
