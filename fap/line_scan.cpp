// The .fap reader's fast paths (line_scan.h): SSE2 where the compiler targets it, portable
// loops otherwise; both give the same verdicts.
#include "fap/line_scan.h"

#include <array>
#include <bit>
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace fap {
namespace {

inline bool is_space(char c) { return c == ' ' || c == '\t'; }
inline bool is_digit(char c) { return unsigned(c - '0') < 10u; }

// Bit k of each: byte k of [p, p + 64) is a blank (space or tab), a '-', a digit.
struct ByteClasses {
  uint64_t blank = 0, minus = 0, digit = 0;
};
inline ByteClasses classify64(const char* p) {
  ByteClasses c;
#if defined(__SSE2__)
  const __m128i space = _mm_set1_epi8(' '), tab = _mm_set1_epi8('\t'), minus = _mm_set1_epi8('-');
  const __m128i zero = _mm_set1_epi8('0'), nine = _mm_set1_epi8(9);
  for (int i = 0; i < 4; ++i) {
    const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16 * i));
    const __m128i d = _mm_sub_epi8(v, zero);  // a digit: 0..9 unsigned
    auto bits = [i](__m128i m) { return uint64_t(unsigned(_mm_movemask_epi8(m))) << (16 * i); };
    c.blank |= bits(_mm_or_si128(_mm_cmpeq_epi8(v, space), _mm_cmpeq_epi8(v, tab)));
    c.minus |= bits(_mm_cmpeq_epi8(v, minus));
    c.digit |= bits(_mm_cmpeq_epi8(_mm_max_epu8(d, nine), nine));
  }
#else
  for (int k = 0; k < 64; ++k) {
    c.blank |= uint64_t(is_space(p[k])) << k;
    c.minus |= uint64_t(p[k] == '-') << k;
    c.digit |= uint64_t(is_digit(p[k])) << k;
  }
#endif
  return c;
}

// The integer of the token [s, s + len) of digits and a leading '-' (as low_level_fast
// checked), without a branch: the 8 bytes that end with the token are loaded (so its
// digits are the top bytes, and no shift by a variable count is needed), then summed in
// pairs, fours, then all eight. `bad` gets a bit set unless there are 1 to 8 digits.
int64_t short_integer(const char* s, int len, uint64_t& bad) {
  static constexpr auto kTop = [] {  // kTop[d]: the top d bytes
    std::array<uint64_t, 16> t{};
    for (int d = 1; d <= 8; ++d) t[size_t(d)] = ~uint64_t(0) << (64 - 8 * d);
    return t;
  }();
  constexpr uint64_t kZeros = 0x3030303030303030u;
  const int neg = s[0] == '-';
  const int digits = len - neg;
  bad |= uint64_t(unsigned(digits - 1) >= 8u);
  uint64_t w;
  std::memcpy(&w, s + len - 8, 8);
  const uint64_t keep = kTop[size_t(digits & 15)];
  uint64_t x = (w & keep) - (kZeros & keep);
  x = x * 10 + (x >> 8);
  x = (((x & 0x000000FF000000FFu) * (100 + (1000000ull << 32))) +
       (((x >> 16) & 0x000000FF000000FFu) * (1 + (10000ull << 32)))) >> 32;
  const int64_t value = int64_t(uint32_t(x)), sign = -int64_t(neg);
  return (value ^ sign) - sign;  // no branch on the sign: it is as random as the values
}

}  // namespace

bool scan_mask_line(const char* p, const char* e, std::bitset<kNumFaps>& mask) {
  const ptrdiff_t len = e - p;
  if (len < 135) return false;
  uint64_t lo = 0, hi = 0;
  unsigned bad = 0;
#if defined(__SSE2__)
  // 16 flags per 32 bytes: xor with "0 0 0 ..." leaves only each flag's low bit.
  const __m128i pattern = _mm_set1_epi16(' ' << 8 | '0'), low_bit = _mm_set1_epi16(1), zero = _mm_setzero_si128();
  for (int k = 0; k < 4; ++k) {
    const __m128i a = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32 * k)), pattern);
    const __m128i b = _mm_xor_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32 * k + 16)), pattern);
    const __m128i stray = _mm_or_si128(_mm_andnot_si128(low_bit, a), _mm_andnot_si128(low_bit, b));
    bad |= unsigned(_mm_movemask_epi8(_mm_cmpeq_epi8(stray, zero))) ^ 0xFFFFu;
    const __m128i flags = _mm_packs_epi16(_mm_and_si128(a, low_bit), _mm_and_si128(b, low_bit));
    lo |= uint64_t(unsigned(_mm_movemask_epi8(_mm_cmpgt_epi8(flags, zero)))) << (16 * k);
  }
#else
  for (int i = 0; i < 64; ++i) {
    unsigned c = unsigned(p[2 * i]) - '0';
    bad |= (c & ~1u) | (unsigned(p[2 * i + 1]) ^ ' ');
    lo |= uint64_t(c & 1) << i;
  }
#endif
  for (int i = 64; i < 68; ++i) {
    unsigned c = unsigned(p[2 * i]) - '0';
    bad |= (c & ~1u) | (i < 67 ? (unsigned(p[2 * i + 1]) ^ ' ') : 0u);
    hi |= uint64_t(c & 1) << (i - 64);
  }
  if (bad) return false;
  const char* q = p + 135;
  while (q < e && is_space(*q)) ++q;
  if (q != e && *q != '#') return false;  // a 69th flag or more: careful path
  mask = std::bitset<kNumFaps>(lo) | (std::bitset<kNumFaps>(hi) << 64);
  return true;
}

// Read token-parallel: the line's bytes
// are classified 16 at a time, which checks the characters and gives every token's start
// and end at once, so no token waits for the previous one's end to be found and each is
// summed without a branch.
bool scan_integer_values(const char* p, const char* e, const char* begin, const char* end, uint64_t lo, uint64_t hi,
                         Frame& f, uint64_t negative[2]) {
  constexpr int kMaxBytes = 1024;
  const ptrdiff_t n = e - p;
  if (n > kMaxBytes || end - e < 64 || p - begin < 8) return false;
  uint16_t start[kMaxBytes / 2 + 1], stop[kMaxBytes / 2 + 1];
  int starts = 0, stops = 0;
  uint64_t before = 1;  // whether the byte before the chunk is a blank
  for (ptrdiff_t k = 0; k <= n; k += 64) {  // to n included: a token may end there
    ByteClasses c = classify64(p + k);
    if (n - k < 64) {  // past the line: blanks
      const uint64_t past = ~uint64_t(0) << (n - k);
      c.blank |= past, c.minus &= ~past, c.digit &= ~past;
    }
    const uint64_t prev = (c.blank << 1) | before;
    // Anything but digits, blanks and a '-' that starts a token goes to the general path.
    if (~(c.blank | c.minus | c.digit) | (c.minus & ~prev)) return false;
    for (uint64_t m = ~c.blank & prev; m; m &= m - 1) start[starts++] = uint16_t(k + std::countr_zero(m));
    for (uint64_t m = c.blank & ~prev; m; m &= m - 1) stop[stops++] = uint16_t(k + std::countr_zero(m));
    before = c.blank >> 63;
  }
  if (starts != std::popcount(lo) + std::popcount(hi)) return false;
  uint64_t bad = 0, below[2] = {0, 0};
  int j = 0;
  for (int word = 0; word < 2; ++word)
    for (uint64_t bits = word ? hi : lo; bits; bits &= bits - 1, ++j) {
      const int i = std::countr_zero(bits) + 64 * word;
      const int64_t v = short_integer(p + start[j], stop[j] - start[j], bad);
      f.v[size_t(i)] = double(v);
      below[word] |= (uint64_t(v) >> 63) << (i - 64 * word);
    }
  if (bad) return false;
  negative[0] = below[0], negative[1] = below[1];
  return true;
}

}  // namespace fap
