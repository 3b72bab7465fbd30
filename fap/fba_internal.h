// The FBA bitstream's building blocks, shared by fba_encoder.cpp and fba_decoder.cpp:
// bits, the syntax-based arithmetic coder and its models, and the syntax tables
// (spec/fba-format.md). Internal to the fap library.
#pragma once

#include <array>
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

// Quantisation (spec/fba-format.md, "Quantisation"). step 0 is fap_quant 0: no quantisation.
int64_t quantise(double x, int step);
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
  void put(uint32_t value, int nbits);  // nbits 0..32
  void put_bit(int b) {
    acc_ = (acc_ << 1) | uint32_t(b & 1);
    if (++nacc_ == 8) flush_byte();
  }
  int64_t bits() const { return int64_t(written_ + buf_.size()) * 8 + nacc_; }
  // Stuffing to the byte boundary (a 0, then 1s; a whole 0x7F when already aligned).
  void stuff_to_byte();
  void drain();  // writes whole bytes to the FILE; throws std::runtime_error on failure
  std::string& bytes() { return buf_; }  // the buffered whole bytes (memory mode)

 private:
  void flush_byte();
  std::FILE* out_;
  std::string buf_;
  uint64_t written_ = 0;  // bytes already given to the FILE
  uint32_t acc_ = 0;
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

// A frequency model over symbols 0..n-1, as H.263 Annex E keeps it: cum[0] is the total,
// cum[i] the frequency of the symbols from i on, cum[n] = 0.
class Model {
 public:
  Model() = default;
  Model(int n, bool adaptive);  // throws std::invalid_argument unless 1 <= n <= kMaxTotal
  int size() const { return n_; }
  bool uniform() const { return !adaptive_; }
  int total() const { return cum_[0]; }
  int cum(int i) const { return cum_[size_t(i)]; }
  void update(int symbol);  // adaptive models count the symbol, halving at kMaxTotal
  int find(int target) const;  // the symbol whose interval holds target

 private:
  int n_ = 0;
  bool adaptive_ = false;
  std::vector<int> cum_;
};

class ArithEncoder {
 public:
  explicit ArithEncoder(BitWriter& w) : w_(w) {}
  void encode(Model& m, int symbol);  // symbol in 0..m.size()-1
  void flush();                       // ends the segment
  int64_t stuffed() const { return stuffed_; }

 private:
  void out(int b);
  void follow(int b);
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
  BitReader& r_;
  uint32_t low_ = 0, high_ = 65535, code_ = 0;
  int zeros_ = 0;
  uint64_t last_stuffing_ = 0;  // position of the last stuffing bit + 1; 0: none
  uint64_t bad_stuffing_ = UINT64_MAX;
  int64_t stuffed_ = 0;
};

}  // namespace fap::fba
