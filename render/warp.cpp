#include "render/warp.h"

#include "render/task_pool.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>

#if defined(__SSE2__)
#include <emmintrin.h>
#define FERI_WARP_SSE2 1
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define FERI_WARP_AVX2 1  // compiled for AVX2 in its own functions, used where the CPU has it
#endif

namespace feri::render {
namespace {

constexpr int kSubBits = 8;               // vertex snapping: 1/256 pixel
constexpr int64_t kSub = 1 << kSubBits;
constexpr int kInterBits = 5;             // sample positions: 1/32 pixel (OpenCV's INTER_BITS)
constexpr int kInterSize = 1 << kInterBits;
constexpr int kAbBits = 10;               // OpenCV's AB_BITS: coordinates in 1/1024 before rounding
constexpr int kAbScale = 1 << kAbBits;
constexpr int kRoundDelta = kAbScale / kInterSize / 2;
constexpr double kMaxCoord = 1e6;         // vertices are clamped here so products fit in int64

// One destination triangle ready for rasterisation.
struct Setup {
  int64_t vx[3], vy[3];  // snapped destination vertices, counter-clockwise in the sense area2 > 0
  int64_t thresh[3];     // per edge i -> i+1: 0 if pixels exactly on it are inside, else 1
  int y0, y1;            // rows covered (inclusive), clipped to the image
  double m[6];           // destination -> source affine map
  bool clamp;            // the source triangle reaches the image border: clamp taps
};

// Round to nearest, ties to even (the current rounding mode), as OpenCV's cvRound.
inline int round_int(double v) {
#if FERI_WARP_SSE2
  return _mm_cvtsd_si32(_mm_set_sd(v));
#else
  return int(std::lrint(v));
#endif
}

inline int64_t floor_div(int64_t a, int64_t b) {  // b > 0
  int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}
inline int64_t ceil_div(int64_t a, int64_t b) {  // b > 0
  int64_t q = a / b;
  return (a % b != 0 && a > 0) ? q + 1 : q;
}

inline int64_t snap(float v) {
  double d = std::clamp(double(v), -kMaxCoord, kMaxCoord);
  return std::llround(d * double(kSub));
}

// Returns false for a degenerate triangle or one entirely outside the image.
bool make_setup(const cv::Point2f s[3], const cv::Point2f d[3], int w, int h, Setup& out) {
  int idx[3] = {0, 1, 2};
  int64_t x[3], y[3];
  for (int i = 0; i < 3; ++i) x[i] = snap(d[i].x), y[i] = snap(d[i].y);
  int64_t area2 = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
  if (area2 == 0) return false;
  if (area2 < 0) std::swap(idx[1], idx[2]);
  for (int i = 0; i < 3; ++i) out.vx[i] = x[idx[i]], out.vy[i] = y[idx[i]];
  for (int i = 0; i < 3; ++i) {
    int j = (i + 1) % 3;
    int64_t dx = out.vx[j] - out.vx[i], dy = out.vy[j] - out.vy[i];
    // Top-left style rule: antisymmetric in the edge direction, so of two triangles
    // sharing an edge (traversed in opposite directions) exactly one owns its pixels.
    bool inclusive = dy > 0 || (dy == 0 && dx < 0);
    out.thresh[i] = inclusive ? 0 : 1;
  }
  int64_t ymin = std::min({out.vy[0], out.vy[1], out.vy[2]});
  int64_t ymax = std::max({out.vy[0], out.vy[1], out.vy[2]});
  int64_t xmin = std::min({out.vx[0], out.vx[1], out.vx[2]});
  int64_t xmax = std::max({out.vx[0], out.vx[1], out.vx[2]});
  int64_t ry0 = std::max<int64_t>(0, ceil_div(ymin, kSub));
  int64_t ry1 = std::min<int64_t>(h - 1, floor_div(ymax, kSub));
  if (ry0 > ry1 || ceil_div(xmin, kSub) > w - 1 || floor_div(xmax, kSub) < 0) return false;
  out.y0 = int(ry0);
  out.y1 = int(ry1);

  // Affine map destination -> source from the three vertex pairs (unsnapped, in double).
  double e1x = double(d[1].x) - d[0].x, e1y = double(d[1].y) - d[0].y;
  double e2x = double(d[2].x) - d[0].x, e2y = double(d[2].y) - d[0].y;
  double det = e1x * e2y - e1y * e2x;
  if (det == 0) return false;
  double f1x = double(s[1].x) - s[0].x, f1y = double(s[1].y) - s[0].y;
  double f2x = double(s[2].x) - s[0].x, f2y = double(s[2].y) - s[0].y;
  // [f1 f2] * inverse([e1 e2])
  double i00 = e2y / det, i01 = -e2x / det, i10 = -e1y / det, i11 = e1x / det;
  out.m[0] = f1x * i00 + f2x * i10;
  out.m[1] = f1x * i01 + f2x * i11;
  out.m[3] = f1y * i00 + f2y * i10;
  out.m[4] = f1y * i01 + f2y * i11;
  out.m[2] = s[0].x - (out.m[0] * d[0].x + out.m[1] * d[0].y);
  out.m[5] = s[0].y - (out.m[3] * d[0].x + out.m[4] * d[0].y);

  // Sample positions stay (up to rounding) inside the source triangle; keep a margin.
  float sxmin = std::min({s[0].x, s[1].x, s[2].x}), sxmax = std::max({s[0].x, s[1].x, s[2].x});
  float symin = std::min({s[0].y, s[1].y, s[2].y}), symax = std::max({s[0].y, s[1].y, s[2].y});
  const float margin = 0.25f;
  // (The vector path loads 8 bytes from each tap pair: keep one more column of margin.)
  out.clamp = !(sxmin >= margin && symin >= margin && sxmax <= w - 3 - margin && symax <= h - 2 - margin);
  return true;
}

// The span [x0, x1] of row y inside the triangle (clipped to [0, w-1]); empty if x0 > x1.
inline void row_span(const Setup& t, int y, int w, int& x0, int& x1) {
  int64_t lo = 0, hi = w - 1;
  const int64_t Y = int64_t(y) << kSubBits;
  for (int i = 0; i < 3; ++i) {
    int j = i == 2 ? 0 : i + 1;
    int64_t dx = t.vx[j] - t.vx[i], dy = t.vy[j] - t.vy[i];
    // E(x) = dx*(Y - ay) - dy*(x*256 - ax) >= thresh  <=>  C - k*x >= thresh
    int64_t c = dx * (Y - t.vy[i]) + dy * t.vx[i];
    int64_t k = dy << kSubBits;
    int64_t th = t.thresh[i];
    if (k == 0) {
      if (c < th) { x0 = 1; x1 = 0; return; }
    } else if (k > 0) {
      hi = std::min(hi, floor_div(c - th, k));
    } else {
      lo = std::max(lo, ceil_div(th - c, -k));
    }
  }
  x0 = int(lo);
  x1 = int(hi);
}

#if FERI_WARP_SSE2
// Bilinear weights per 1/32 position, laid out for the two madd steps below:
// lo = [w00 w10 w00 w10 w00 w10 w01 w11], hi = [w01 w11 w01 w11 0 0 0 0].
struct WeightTable {
  alignas(16) int16_t v[kInterSize * kInterSize][2][8];
  WeightTable() {
    for (int fy = 0; fy < kInterSize; ++fy)
      for (int fx = 0; fx < kInterSize; ++fx) {
        const int16_t w00 = int16_t((kInterSize - fx) * (kInterSize - fy)), w01 = int16_t(fx * (kInterSize - fy));
        const int16_t w10 = int16_t((kInterSize - fx) * fy), w11 = int16_t(fx * fy);
        int16_t* lo = v[fy * kInterSize + fx][0];
        int16_t* hi = v[fy * kInterSize + fx][1];
        const int16_t l[8] = {w00, w10, w00, w10, w00, w10, w01, w11}, h[8] = {w01, w11, w01, w11, 0, 0, 0, 0};
        std::memcpy(lo, l, sizeof l);
        std::memcpy(hi, h, sizeof h);
      }
  }
};
const WeightTable kWeights;

// One pixel from its top-left tap pointers; returns b | g << 8 | r << 16 in the low bytes.
inline uint32_t sample_sse2(const uchar* p0, const uchar* p1, int widx) {
  const __m128i zero = _mm_setzero_si128();
  __m128i a, b;
  {
    uint64_t r0, r1;
    std::memcpy(&r0, p0, 8);
    std::memcpy(&r1, p1, 8);
    a = _mm_unpacklo_epi8(_mm_cvtsi64_si128(int64_t(r0)), zero);  // b0 g0 r0 b1 g1 r1 . .
    b = _mm_unpacklo_epi8(_mm_cvtsi64_si128(int64_t(r1)), zero);  // row below
  }
  const __m128i* w = reinterpret_cast<const __m128i*>(kWeights.v[widx]);
  __m128i lo = _mm_madd_epi16(_mm_unpacklo_epi16(a, b), _mm_load_si128(w));      // b0, g0, r0, b1 (partial)
  __m128i hi = _mm_madd_epi16(_mm_unpackhi_epi16(a, b), _mm_load_si128(w + 1));  // g1, r1, 0, 0
  __m128i sum = _mm_add_epi32(_mm_add_epi32(lo, _mm_srli_si128(lo, 12)), _mm_slli_si128(hi, 4));
  sum = _mm_srai_epi32(_mm_add_epi32(sum, _mm_set1_epi32(1 << (2 * kInterBits - 1))), 2 * kInterBits);
  sum = _mm_packs_epi32(sum, sum);
  return uint32_t(_mm_cvtsi128_si32(_mm_packus_epi16(sum, sum)));
}
#endif

// Row y's map to the source, in 1/32 pixel: X(x) = (X0 + round(ax * x)) >> 5, as OpenCV's
// warpAffine: row offset rounded to 1/1024, column term rounded per pixel, then to 1/32.
struct RowMap {
  int X0, Y0;
  double ax, ay;
  RowMap(const Setup& t, int y)
      : X0(round_int((t.m[1] * y + t.m[2]) * kAbScale) + kRoundDelta),
        Y0(round_int((t.m[4] * y + t.m[5]) * kAbScale) + kRoundDelta),
        ax(t.m[0] * kAbScale),
        ay(t.m[3] * kAbScale) {}
  int X(int x) const { return (X0 + round_int(ax * x)) >> (kAbBits - kInterBits); }
  int Y(int x) const { return (Y0 + round_int(ay * x)) >> (kAbBits - kInterBits); }
};

// Whether every tap of pixel x lies where the unclamped path may read (8 bytes from each
// tap pair: columns 0..w-3, rows 0..h-2).
bool taps_inside(const RowMap& r, int w, int h, int x) {
  const int ix = r.X(x) >> kInterBits, iy = r.Y(x) >> kInterBits;
  return ix >= 0 && ix <= w - 3 && iy >= 0 && iy <= h - 2;
}

// The pixels of the span [x0, x1] whose taps are inside, [a, b] (empty if a > b). The map
// is monotone along the row, so they are one run and the others lie at the span's ends: a
// triangle reaching the image border (clamp) clamps only those, and the rest of its span
// takes the vector path, with the same pixels.
void inside_run(const RowMap& r, int w, int h, int x0, int x1, int& a, int& b) {
  a = x0, b = x1;
  while (a <= b && !taps_inside(r, w, h, a)) ++a;
  while (b > a && !taps_inside(r, w, h, b)) --b;
}

#if FERI_WARP_AVX2
#define FERI_AVX2 __attribute__((target("avx2")))
// Pixels k and k + 4 of eight, one per 128-bit half: each half holds the pixel's 8 bytes
// from its top-left tap (b g r of it and of the tap right of it), then the 8 below. Plain
// loads: on the CPUs measured a gather of the same bytes cost more than the rest of the loop.
FERI_AVX2 inline __m256i taps_avx2(const uchar* top, const uchar* bottom, const int* off, int k) {
  int64_t q[4];
  std::memcpy(&q[0], top + off[k], 8);
  std::memcpy(&q[1], bottom + off[k], 8);
  std::memcpy(&q[2], top + off[k + 4], 8);
  std::memcpy(&q[3], bottom + off[k + 4], 8);
  const __m128i lo = _mm_insert_epi64(_mm_cvtsi64_si128(q[0]), q[1], 1);
  const __m128i hi = _mm_insert_epi64(_mm_cvtsi64_si128(q[2]), q[3], 1);
  return _mm256_inserti128_si256(_mm256_castsi128_si256(lo), hi, 1);
}

// The two pixels of taps_avx2's halves, each channel interpolated across the row first and
// then down: (p00 (32-fx) + p01 fx) (32-fy) + (p10 (32-fx) + p11 fx) fy is the scalar
// path's sum, term for term. wx holds (32-fx, fx) as bytes, wy (32-fy, fy) as 16-bit
// values, for each half's pixel. Returns per half b g r and a spare channel, 32 bits each.
FERI_AVX2 inline __m256i bilinear2_avx2(__m256i taps, __m256i wx, __m256i wy) {
  // top b0 b1 g0 g1 r0 r1, bottom b0 b1 ..., then the spare bytes: the pairs of each sum
  const __m256i pairs = _mm256_setr_epi8(0, 3, 8, 11, 1, 4, 9, 12, 2, 5, 10, 13, 6, 7, 14, 15,  //
                                         0, 3, 8, 11, 1, 4, 9, 12, 2, 5, 10, 13, 6, 7, 14, 15);
  const __m256i rows = _mm256_maddubs_epi16(_mm256_shuffle_epi8(taps, pairs), wx);  // at most 255 * 32
  const __m256i sum = _mm256_madd_epi16(rows, wy);
  return _mm256_srai_epi32(_mm256_add_epi32(sum, _mm256_set1_epi32(1 << (2 * kInterBits - 1))), 2 * kInterBits);
}

// Copies n < 24 bytes with a few overlapping moves (n is a multiple of 3).
inline void copy_short(uchar* d, const uchar* s, size_t n) {
  if (n >= 16) {
    std::memcpy(d, s, 16), std::memcpy(d + n - 16, s + n - 16, 16);
  } else if (n >= 8) {
    std::memcpy(d, s, 8), std::memcpy(d + n - 8, s + n - 8, 8);
  } else if (n >= 4) {
    std::memcpy(d, s, 4), std::memcpy(d + n - 4, s + n - 4, 4);
  } else {
    std::memcpy(d, s, 2), d[n - 1] = s[n - 1];
  }
}

// An unclamped span from x to x1, eight pixels at a time; the lanes past x1 of the last
// eight repeat x1's pixel (whose taps are inside) and are not stored. The same sums as the
// other paths, so the same pixels.
FERI_AVX2 void warp_span_avx2(const RowMap& r, const uchar* base, int step, uchar* d, int x, int x1) {
  const __m256d vax = _mm256_set1_pd(r.ax), vay = _mm256_set1_pd(r.ay), eight = _mm256_set1_pd(8.0);
  const __m256d last = _mm256_set1_pd(double(x1));
  const __m256i vX0 = _mm256_set1_epi32(r.X0), vY0 = _mm256_set1_epi32(r.Y0);
  const __m256i frac = _mm256_set1_epi32(kInterSize - 1), one = _mm256_set1_epi32(kInterSize);
  const __m256i vstep = _mm256_set1_epi32(step), pixel = _mm256_set1_epi32(3);  // bytes per pixel
  const __m256i pack = _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1,  //
                                        0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1);
  alignas(32) int off[8];
  __m256d vx0 = _mm256_setr_pd(x, x + 1, x + 2, x + 3), vx1 = _mm256_setr_pd(x + 4, x + 5, x + 6, x + 7);
  for (; x <= x1; x += 8, d += 24) {
    const __m256d xa = _mm256_min_pd(vx0, last), xb = _mm256_min_pd(vx1, last);
    vx0 = _mm256_add_pd(vx0, eight), vx1 = _mm256_add_pd(vx1, eight);
    const __m256i X = _mm256_srai_epi32(
        _mm256_add_epi32(_mm256_setr_m128i(_mm256_cvtpd_epi32(_mm256_mul_pd(vax, xa)), _mm256_cvtpd_epi32(_mm256_mul_pd(vax, xb))), vX0),
        kAbBits - kInterBits);
    const __m256i Y = _mm256_srai_epi32(
        _mm256_add_epi32(_mm256_setr_m128i(_mm256_cvtpd_epi32(_mm256_mul_pd(vay, xa)), _mm256_cvtpd_epi32(_mm256_mul_pd(vay, xb))), vY0),
        kAbBits - kInterBits);
    const __m256i fx = _mm256_and_si256(X, frac), fy = _mm256_and_si256(Y, frac);
    _mm256_store_si256(reinterpret_cast<__m256i*>(off),
                       _mm256_add_epi32(_mm256_mullo_epi32(_mm256_srai_epi32(Y, kInterBits), vstep),
                                        _mm256_mullo_epi32(_mm256_srai_epi32(X, kInterBits), pixel)));
    // Read back from memory: cheaper than extracting each lane.
    __asm__("" : "+m"(off));
    __m256i wx = _mm256_or_si256(_mm256_sub_epi32(one, fx), _mm256_slli_epi32(fx, 8));  // bytes 32 - fx, fx
    wx = _mm256_or_si256(wx, _mm256_slli_epi32(wx, 16));
    const __m256i wy = _mm256_or_si256(_mm256_sub_epi32(one, fy), _mm256_slli_epi32(fy, 16));  // 32 - fy, fy
    const uchar* below = base + step;
#define FERI_PIXELS(k, imm) bilinear2_avx2(taps_avx2(base, below, off, k), _mm256_shuffle_epi32(wx, imm), _mm256_shuffle_epi32(wy, imm))
    const __m256i p01 = _mm256_packs_epi32(FERI_PIXELS(0, 0x00), FERI_PIXELS(1, 0x55));  // pixels 0 1 | 4 5
    const __m256i p23 = _mm256_packs_epi32(FERI_PIXELS(2, 0xAA), FERI_PIXELS(3, 0xFF));  // pixels 2 3 | 6 7
#undef FERI_PIXELS
    // 4 pixels of 4 bytes per half -> 4 pixels of 3 bytes, then 4 spare bytes
    const __m256i bgr = _mm256_shuffle_epi8(_mm256_packus_epi16(p01, p23), pack);
    if (x + 7 <= x1) {  // the first half's 16-byte store runs 4 bytes into the second half, stored after it
      _mm_storeu_si128(reinterpret_cast<__m128i*>(d), _mm256_castsi256_si128(bgr));
      const __m128i second = _mm256_extracti128_si256(bgr, 1);
      _mm_storel_epi64(reinterpret_cast<__m128i*>(d + 12), second);
      const uint32_t last4 = uint32_t(_mm_cvtsi128_si32(_mm_srli_si128(second, 8)));
      std::memcpy(d + 20, &last4, 4);
    } else {
      alignas(32) uchar out[32];
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out), _mm256_castsi256_si128(bgr));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 12), _mm256_extracti128_si256(bgr, 1));
      copy_short(d, out, size_t(3 * (x1 - x + 1)));
    }
  }
}

const bool kHasAvx2 = __builtin_cpu_supports("avx2");
#endif

template <bool Clamp>
void warp_span(const RowMap& r, const cv::Mat& src, uchar* drow, int x0, int x1, [[maybe_unused]] bool avx2 = false) {
  const int w = src.cols, h = src.rows;
  const size_t step = src.step[0];
  const uchar* base = src.data;
  const int X0 = r.X0, Y0 = r.Y0;
  const double ax = r.ax, ay = r.ay;
  uchar* d = drow + 3 * x0;
  int x = x0;
#if FERI_WARP_SSE2
  if constexpr (!Clamp) {
#if FERI_WARP_AVX2
    if (avx2) {
      warp_span_avx2(r, base, int(step), d, x, x1);
      return;
    }
#endif
    // Two pixels at a time: both coordinates of both pixels rounded in one instruction
    // each (_mm_cvtpd_epi32 rounds like cvRound).
    const __m128d vax = _mm_set1_pd(ax), vay = _mm_set1_pd(ay), two = _mm_set1_pd(2.0);
    const __m128i vX0 = _mm_set1_epi32(X0), vY0 = _mm_set1_epi32(Y0);
    __m128d vx = _mm_set_pd(double(x + 1), double(x));
    auto put = [&](int X, int Y, bool last) {
      const uchar* p0 = base + size_t(Y >> kInterBits) * step + 3 * (X >> kInterBits);
      const uint32_t v = sample_sse2(p0, p0 + step, (Y & (kInterSize - 1)) * kInterSize + (X & (kInterSize - 1)));
      if (!last) {
        std::memcpy(d, &v, 4);  // the fourth byte is overwritten by the next pixel
      } else {
        d[0] = uchar(v), d[1] = uchar(v >> 8), d[2] = uchar(v >> 16);
      }
      d += 3;
    };
    for (; x + 1 <= x1; x += 2) {
      __m128i X = _mm_srai_epi32(_mm_add_epi32(_mm_cvtpd_epi32(_mm_mul_pd(vax, vx)), vX0), kAbBits - kInterBits);
      __m128i Y = _mm_srai_epi32(_mm_add_epi32(_mm_cvtpd_epi32(_mm_mul_pd(vay, vx)), vY0), kAbBits - kInterBits);
      vx = _mm_add_pd(vx, two);
      put(_mm_cvtsi128_si32(X), _mm_cvtsi128_si32(Y), false);
      put(_mm_cvtsi128_si32(_mm_srli_si128(X, 4)), _mm_cvtsi128_si32(_mm_srli_si128(Y, 4)), x + 1 == x1);
    }
    if (x == x1)
      put((X0 + round_int(ax * x)) >> (kAbBits - kInterBits), (Y0 + round_int(ay * x)) >> (kAbBits - kInterBits), true);
    return;
  }
#endif
  for (; x <= x1; ++x, d += 3) {
    const int X = (X0 + round_int(ax * x)) >> (kAbBits - kInterBits);
    const int Y = (Y0 + round_int(ay * x)) >> (kAbBits - kInterBits);
    const int ix = X >> kInterBits, iy = Y >> kInterBits;
    const int fx = X & (kInterSize - 1), fy = Y & (kInterSize - 1);
    const int w00 = (kInterSize - fx) * (kInterSize - fy), w01 = fx * (kInterSize - fy);
    const int w10 = (kInterSize - fx) * fy, w11 = fx * fy;
    const uchar *p00, *p01, *p10, *p11;
    if constexpr (Clamp) {
      const int xa = std::clamp(ix, 0, w - 1), xb = std::clamp(ix + 1, 0, w - 1);
      const int ya = std::clamp(iy, 0, h - 1), yb = std::clamp(iy + 1, 0, h - 1);
      const uchar* ra = base + size_t(ya) * step;
      const uchar* rb = base + size_t(yb) * step;
      p00 = ra + 3 * xa, p01 = ra + 3 * xb, p10 = rb + 3 * xa, p11 = rb + 3 * xb;
    } else {
      p00 = base + size_t(iy) * step + 3 * ix;
      p01 = p00 + 3, p10 = p00 + step, p11 = p10 + 3;
    }
    constexpr int kHalf = 1 << (2 * kInterBits - 1);
    d[0] = uchar((p00[0] * w00 + p01[0] * w01 + p10[0] * w10 + p11[0] * w11 + kHalf) >> (2 * kInterBits));
    d[1] = uchar((p00[1] * w00 + p01[1] * w01 + p10[1] * w10 + p11[1] * w11 + kHalf) >> (2 * kInterBits));
    d[2] = uchar((p00[2] * w00 + p01[2] * w01 + p10[2] * w10 + p11[2] * w11 + kHalf) >> (2 * kInterBits));
  }
}

}  // namespace


Warper::Warper(int threads, Path path) : path_(path) {
  pool_ = std::make_unique<TaskPool>(threads);
}
Warper::~Warper() = default;
int Warper::threads() const { return pool_->threads(); }

void Warper::warp(const cv::Mat& src, std::span<const cv::Point2f> src_pts, std::span<const cv::Point2f> dst_pts,
                  std::span<const Tri> triangles, cv::Mat& dst) {
  if (src.type() != CV_8UC3 || src.empty()) throw std::invalid_argument("warp: the source image must be 8-bit BGR");
  if (src_pts.size() != dst_pts.size())
    throw std::invalid_argument("warp: " + std::to_string(src_pts.size()) + " source vertices but " +
                                std::to_string(dst_pts.size()) + " destination vertices");
  const int w = src.cols, h = src.rows;
  if (dst.data == src.data && !dst.empty()) throw std::invalid_argument("warp: destination shares the source image");
  dst.create(h, w, CV_8UC3);
  if (dst.datastart < src.dataend && src.datastart < dst.dataend)
    throw std::invalid_argument("warp: destination overlaps the source image");

  std::vector<Setup> setups;
  setups.reserve(triangles.size());
  const int n = int(src_pts.size());
  for (const Tri& t : triangles) {
    cv::Point2f s[3], d[3];
    bool moved = false;
    for (int i = 0; i < 3; ++i) {
      if (t[i] < 0 || t[i] >= n)
        throw std::invalid_argument("warp: triangle vertex index " + std::to_string(t[i]) + " out of range (" +
                                    std::to_string(n) + " vertices)");
      s[i] = src_pts[t[i]];
      d[i] = dst_pts[t[i]];
      moved |= s[i] != d[i];
    }
    if (!moved) continue;  // identity map: the copied source pixels are already right
    Setup st;
    if (make_setup(s, d, w, h, st)) setups.push_back(st);
  }

  // Row bands, a few per thread so uneven work balances out.
  const int nthreads = threads();
  const int bands = std::min(h, nthreads == 1 ? 1 : nthreads * 6);
  std::atomic<int64_t> pixels{0};
#if FERI_WARP_AVX2
  const bool avx2 = path_ == Path::kBest && kHasAvx2;
#else
  const bool avx2 = false;
#endif
  std::function<void(int)> job = [&](int b) {
    const int r0 = int(int64_t(h) * b / bands), r1 = int(int64_t(h) * (b + 1) / bands);  // [r0, r1)
    const size_t row_bytes = size_t(w) * 3;
    if (src.isContinuous() && dst.isContinuous()) {
      std::memcpy(dst.ptr(r0), src.ptr(r0), row_bytes * size_t(r1 - r0));
    } else {
      for (int y = r0; y < r1; ++y) std::memcpy(dst.ptr(y), src.ptr(y), row_bytes);
    }
    int64_t count = 0;
    for (const Setup& t : setups) {
      const int y0 = std::max(t.y0, r0), y1 = std::min(t.y1, r1 - 1);
      for (int y = y0; y <= y1; ++y) {
        int x0, x1;
        row_span(t, y, w, x0, x1);
        if (x0 > x1) continue;
        count += x1 - x0 + 1;
        const RowMap r(t, y);
        uchar* row = dst.ptr(y);
        if (path_ == Path::kScalar) {
          warp_span<true>(r, src, row, x0, x1);
        } else if (!t.clamp) {
          warp_span<false>(r, src, row, x0, x1, avx2);
        } else {
          int a, b;
          inside_run(r, w, h, x0, x1, a, b);
          if (x0 < a) warp_span<true>(r, src, row, x0, a - 1);
          if (a <= b) warp_span<false>(r, src, row, a, b, avx2);
          if (std::max(a, b + 1) <= x1) warp_span<true>(r, src, row, std::max(a, b + 1), x1);
        }
      }
    }
    pixels.fetch_add(count, std::memory_order_relaxed);
  };
  pool_->run(bands, job);
  stats_.triangles_warped = int(setups.size());
  stats_.pixels_warped = pixels.load();
}

cv::Mat coverage(std::span<const cv::Point2f> pts, std::span<const Tri> triangles, cv::Size size) {
  cv::Mat count(size, CV_8U, cv::Scalar(0));
  const int n = int(pts.size());
  for (const Tri& t : triangles) {
    cv::Point2f d[3];
    for (int i = 0; i < 3; ++i) {
      if (t[i] < 0 || t[i] >= n) throw std::invalid_argument("coverage: triangle vertex index out of range");
      d[i] = pts[t[i]];
    }
    Setup st;
    if (!make_setup(d, d, size.width, size.height, st)) continue;
    for (int y = st.y0; y <= st.y1; ++y) {
      int x0, x1;
      row_span(st, y, size.width, x0, x1);
      uchar* row = count.ptr(y);
      for (int x = x0; x <= x1; ++x) row[x] = uchar(std::min(255, row[x] + 1));
    }
  }
  return count;
}

cv::Mat warp_mesh(const cv::Mat& src, std::span<const cv::Point2f> src_pts, std::span<const cv::Point2f> dst_pts,
                  std::span<const Tri> triangles) {
  Warper w(1);
  cv::Mat out;
  w.warp(src, src_pts, dst_pts, triangles, out);
  return out;
}

}  // namespace feri::render
