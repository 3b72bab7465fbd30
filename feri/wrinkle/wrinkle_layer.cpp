#include "feri/wrinkle/wrinkle_layer.h"

#include "feri/wrinkle/model_file.h"
#include "feri/wrinkle/train_video.h"
#include "render/bilinear.h"
#include "render/task_pool.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#if defined(__x86_64__)
#include <immintrin.h>
#define FERI_AVX2 1
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace feri {

namespace {

constexpr int kMaskSamples = MaskOptions{}.samples;

// render::sample_bilinear (render/bilinear.h) for a point that needs no clamping: the same arithmetic.
inline float bilinear_inside(const float* r0, size_t stride, float u, float v) {
  const int xi = int(u), yi = int(v);
  const float fx = u - float(xi), fy = v - float(yi);
  const float* a = r0 + size_t(yi) * stride + size_t(xi);
  const float* b = a + stride;
  const float top = a[0] + fx * (a[1] - a[0]), bottom = b[0] + fx * (b[1] - b[0]);
  return top + fy * (bottom - top);
}

// q = p * r per channel (p == q in the frame path).
inline void multiply_pixel(const uchar* p, uchar* q, float r) {
  q[0] = cv::saturate_cast<uchar>(float(p[0]) * r);
  q[1] = cv::saturate_cast<uchar>(float(p[1]) * r);
  q[2] = cv::saturate_cast<uchar>(float(p[2]) * r);
}

#if defined(__SSE2__)
// Four pixels of a span at once (SSE2, the x86-64 baseline): the bilinear samples and the
// multiply with the scalar path's operations in the same order (cvtps rounds to nearest even
// as cvRound does; the two packs saturate as saturate_cast<uchar> does). Lanes in `keep`
// (pixels outside W, or past the span's end) get the factor 1, which leaves them as they are.
inline void multiply4(uchar* q, __m128 keep, const float* r0, float stride, __m128 U, __m128 V) {
  const __m128i XI = _mm_cvttps_epi32(U), YI = _mm_cvttps_epi32(V);  // >= 0: truncation is int()
  const __m128 XF = _mm_cvtepi32_ps(XI), YF = _mm_cvtepi32_ps(YI);
  const __m128 FX = _mm_sub_ps(U, XF), FY = _mm_sub_ps(V, YF);
  // Lane i's top-left sample index y * stride + x, exact in float (R has < 2^24 pixels).
  const __m128i I = _mm_cvttps_epi32(_mm_add_ps(_mm_mul_ps(YF, _mm_set1_ps(stride)), XF));
  const float* p0 = r0 + _mm_cvtsi128_si32(I);
  const float* p1 = r0 + _mm_cvtsi128_si32(_mm_shuffle_epi32(I, 1));
  const float* p2 = r0 + _mm_cvtsi128_si32(_mm_shuffle_epi32(I, 2));
  const float* p3 = r0 + _mm_cvtsi128_si32(_mm_shuffle_epi32(I, 3));
  const size_t st = size_t(stride);
  // Each lane's two horizontal neighbours in one 8-byte load per row (built in registers: a
  // 16-byte load of four separate stores would stall on store forwarding).
  auto pair = [](const float* a) { return _mm_castsi128_ps(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(a))); };
  const __m128 t01 = _mm_movelh_ps(pair(p0), pair(p1)), t23 = _mm_movelh_ps(pair(p2), pair(p3));
  const __m128 b01 = _mm_movelh_ps(pair(p0 + st), pair(p1 + st)), b23 = _mm_movelh_ps(pair(p2 + st), pair(p3 + st));
  const __m128 A0 = _mm_shuffle_ps(t01, t23, _MM_SHUFFLE(2, 0, 2, 0)), A1 = _mm_shuffle_ps(t01, t23, _MM_SHUFFLE(3, 1, 3, 1));
  const __m128 B0 = _mm_shuffle_ps(b01, b23, _MM_SHUFFLE(2, 0, 2, 0)), B1 = _mm_shuffle_ps(b01, b23, _MM_SHUFFLE(3, 1, 3, 1));
  const __m128 top = _mm_add_ps(A0, _mm_mul_ps(FX, _mm_sub_ps(A1, A0)));
  const __m128 bottom = _mm_add_ps(B0, _mm_mul_ps(FX, _mm_sub_ps(B1, B0)));
  __m128 R = _mm_add_ps(top, _mm_mul_ps(FY, _mm_sub_ps(bottom, top)));
  R = _mm_or_ps(_mm_andnot_ps(keep, R), _mm_and_ps(keep, _mm_set1_ps(1.0f)));
  const __m128i zero = _mm_setzero_si128();
  int tail;
  std::memcpy(&tail, q + 8, 4);
  const __m128i p8 = _mm_unpacklo_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(q)), _mm_cvtsi32_si128(tail));
  const __m128i lo = _mm_unpacklo_epi8(p8, zero), hi = _mm_unpackhi_epi8(p8, zero);
  const __m128 c0 = _mm_cvtepi32_ps(_mm_unpacklo_epi16(lo, zero)), c1 = _mm_cvtepi32_ps(_mm_unpackhi_epi16(lo, zero));
  const __m128 c2 = _mm_cvtepi32_ps(_mm_unpacklo_epi16(hi, zero));
  // Channel factors: r0 r0 r0 r1 | r1 r1 r2 r2 | r2 r3 r3 r3.
  const __m128 f0 = _mm_shuffle_ps(R, R, _MM_SHUFFLE(1, 0, 0, 0)), f1 = _mm_shuffle_ps(R, R, _MM_SHUFFLE(2, 2, 1, 1));
  const __m128 f2 = _mm_shuffle_ps(R, R, _MM_SHUFFLE(3, 3, 3, 2));
  const __m128i i0 = _mm_cvtps_epi32(_mm_mul_ps(c0, f0)), i1 = _mm_cvtps_epi32(_mm_mul_ps(c1, f1));
  const __m128i i2 = _mm_cvtps_epi32(_mm_mul_ps(c2, f2));
  const __m128i out = _mm_packus_epi16(_mm_packs_epi32(i0, i1), _mm_packs_epi32(i2, zero));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(q), out);
  tail = _mm_cvtsi128_si32(_mm_srli_si128(out, 8));
  std::memcpy(q + 8, &tail, 4);
}

// Lanes whose mask byte is 0 (outside W) or whose index is >= n (past the span).
inline __m128 keep_lanes(const uchar* w, int n) {
  int wm;
  std::memcpy(&wm, w, 4);
  const __m128i zero = _mm_setzero_si128();
  const __m128i out_w = _mm_cmpeq_epi32(_mm_unpacklo_epi16(_mm_unpacklo_epi8(_mm_cvtsi32_si128(wm), zero), zero), zero);
  const __m128i past = _mm_cmpgt_epi32(_mm_setr_epi32(1, 2, 3, 4), _mm_set1_epi32(n));
  return _mm_castsi128_ps(_mm_or_si128(out_w, past));
}
#endif

#if defined(FERI_AVX2)
// The render path's two per-frame loops in AVX2, called only when the CPU has it (GCC and
// Clang compile these functions alone for it). photo_run_avx2 does sample_bilinear's and
// multiply_pixel's arithmetic in their order (no FMA: it would round differently);
// rebuild_avx2 sums in another order than Eigen's, so R may differ in the last bit.

// out = base + basis * c: n rows, m columns (column-major), 32 rows at a time in registers.
__attribute__((target("avx2"))) void rebuild_avx2(const float* base, const float* basis, size_t n, const float* c, size_t m,
                                                  float* out) {
  size_t i = 0;
  for (; i + 32 <= n; i += 32) {
    __m256 a0 = _mm256_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
    for (size_t k = 0; k < m; ++k) {
      const float* col = basis + k * n + i;
      const __m256 ck = _mm256_set1_ps(c[k]);
      a0 = _mm256_add_ps(a0, _mm256_mul_ps(_mm256_loadu_ps(col), ck));
      a1 = _mm256_add_ps(a1, _mm256_mul_ps(_mm256_loadu_ps(col + 8), ck));
      a2 = _mm256_add_ps(a2, _mm256_mul_ps(_mm256_loadu_ps(col + 16), ck));
      a3 = _mm256_add_ps(a3, _mm256_mul_ps(_mm256_loadu_ps(col + 24), ck));
    }
    _mm256_storeu_ps(out + i, _mm256_add_ps(a0, _mm256_loadu_ps(base + i)));
    _mm256_storeu_ps(out + i + 8, _mm256_add_ps(a1, _mm256_loadu_ps(base + i + 8)));
    _mm256_storeu_ps(out + i + 16, _mm256_add_ps(a2, _mm256_loadu_ps(base + i + 16)));
    _mm256_storeu_ps(out + i + 24, _mm256_add_ps(a3, _mm256_loadu_ps(base + i + 24)));
  }
  for (; i < n; ++i) {
    float a = 0;
    for (size_t k = 0; k < m; ++k) a += basis[k * n + i] * c[k];
    out[i] = a + base[i];
  }
}

// 8 bytes times their factors (R permuted by f), rounded as cvRound, as 8 int16.
__attribute__((target("avx2"))) inline __m128i channels_avx2(const uchar* bytes, __m256 R, __m256i f) {
  const __m256 c = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(bytes))));
  const __m256i o = _mm256_cvtps_epi32(_mm256_mul_ps(c, _mm256_permutevar8x32_ps(R, f)));
  return _mm_packs_epi32(_mm256_castsi256_si128(o), _mm256_extracti128_si256(o, 1));
}

// q = p * R for a run, eight pixels at a time: R (w x h, continuous) sampled as
// sample_bilinear samples it at (u[j], v[j]), already clamped to R. The last group ends at
// the run's end and may overlap the one before (q is a function of p alone). Returns how
// many pixels it did: all of them, or none for a run shorter than 8.
__attribute__((target("avx2"))) int photo_run_avx2(const uchar* p, uchar* q, int count, const float* r0, int w, int h,
                                                   const float* u, const float* v) {
  const __m256i S = _mm256_set1_epi32(w), xmax = _mm256_set1_epi32(w - 2), ymax = _mm256_set1_epi32(h - 2);
  // Each channel's factor: pixel j's R for bytes 3j..3j+2 of the 24.
  const __m256i f0 = _mm256_setr_epi32(0, 0, 0, 1, 1, 1, 2, 2), f1 = _mm256_setr_epi32(2, 3, 3, 3, 4, 4, 4, 5),
                f2 = _mm256_setr_epi32(5, 5, 6, 6, 6, 7, 7, 7);
  if (count < 8) return 0;
  for (int next = 0; next < count;) {
    const int i = std::min(next, count - 8);
    next = i + 8;
    const __m256 U = _mm256_loadu_ps(u + i), V = _mm256_loadu_ps(v + i);
    // >= 0: truncation is int(); the last column and row read their neighbours' cell.
    const __m256i XI = _mm256_min_epi32(_mm256_cvttps_epi32(U), xmax), YI = _mm256_min_epi32(_mm256_cvttps_epi32(V), ymax);
    const __m256 FX = _mm256_sub_ps(U, _mm256_cvtepi32_ps(XI)), FY = _mm256_sub_ps(V, _mm256_cvtepi32_ps(YI));
    const __m256i I = _mm256_add_epi32(_mm256_mullo_epi32(YI, S), XI);
    const __m256 A0 = _mm256_i32gather_ps(r0, I, 4), A1 = _mm256_i32gather_ps(r0 + 1, I, 4);
    const __m256 B0 = _mm256_i32gather_ps(r0 + w, I, 4), B1 = _mm256_i32gather_ps(r0 + w + 1, I, 4);
    const __m256 top = _mm256_add_ps(A0, _mm256_mul_ps(FX, _mm256_sub_ps(A1, A0)));
    const __m256 bottom = _mm256_add_ps(B0, _mm256_mul_ps(FX, _mm256_sub_ps(B1, B0)));
    const __m256 R = _mm256_add_ps(top, _mm256_mul_ps(FY, _mm256_sub_ps(bottom, top)));
    const uchar* b = p + 3 * i;
    const __m128i w0 = channels_avx2(b, R, f0), w1 = channels_avx2(b + 8, R, f1), w2 = channels_avx2(b + 16, R, f2);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(q + 3 * i), _mm_packus_epi16(w0, w1));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(q + 3 * i + 16), _mm_packus_epi16(w2, w2));
  }
  return count;
}
#endif

}  // namespace


WrinkleLayer::~WrinkleLayer() = default;

WrinkleLayer::WrinkleLayer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target,
                           const WrinkleOptions& o)
    : pool_(std::make_unique<render::TaskPool>(o.threads)),
      model_(model ? std::move(model) : throw std::invalid_argument("wrinkle layer: no model")),
      mesh_(&target.mesh),
      opt_(o),
      svr_(model_->svr) {
#if defined(FERI_AVX2)
  avx2_ = o.avx2 && __builtin_cpu_supports("avx2");
#endif
  if (model_->mesh.size() != target.mesh.vertices.size())
    throw std::invalid_argument("wrinkle layer: the model's canonical mesh has " + std::to_string(model_->mesh.size()) +
                                " vertices but the face has " + std::to_string(target.mesh.vertices.size()) +
                                " (a different mesh template)");
  smooth_components();
  select_triangles();
  coef_.resize(size_t(model_->components()));
  prepare_masks();
  prepare_photo(target);
}

// The mean and the eigen FERIs smoothed once (the smoothing is linear), on support_.
void WrinkleLayer::smooth_components() {
  const WrinkleModel& m = *model_;
  const cv::Size cs = m.canonical;
  auto blur = [&](cv::Mat& img) {
    if (opt_.sigma > 0) cv::GaussianBlur(img, img, {0, 0}, opt_.sigma, opt_.sigma, cv::BORDER_REPLICATE);
  };
  auto scatter = [&](const Eigen::Ref<const Eigen::VectorXf>& v, float outside) {
    cv::Mat img(cs, CV_32F, cv::Scalar(outside));
    float* r = img.ptr<float>(0);
    for (size_t i = 0; i < m.pixels.size(); ++i) r[m.pixels[i]] = v(Eigen::Index(i));
    return img;
  };

  // Where the smoothed eigen FERIs can be non-zero: the model's pixels spread by the blur
  // (its weights are all positive, so the blurred indicator is > 0 exactly there).
  cv::Mat reach = scatter(Eigen::VectorXf::Ones(Eigen::Index(m.pixels.size())), 0.0f);
  blur(reach);
  for (int p = 0; p < cs.area(); ++p)
    if (reach.ptr<float>(0)[p] != 0.0f) support_.push_back(p);
  const Eigen::Index n = Eigen::Index(support_.size());
  auto gather = [&](const cv::Mat& img, Eigen::Ref<Eigen::VectorXf> out) {
    const float* r = img.ptr<float>(0);
    for (Eigen::Index i = 0; i < n; ++i) out(i) = r[support_[size_t(i)]];
  };
  r_ = scatter(m.mean, 1.0f);  // the mean FERI, 1 outside its pixels
  blur(r_);
  base_.resize(n);
  gather(r_, base_);
  if (opt_.strength != 1.0f) cv::pow(r_, opt_.strength, r_);  // outside support_ it stays so
  basis_.resize(n, m.components());
  for (int k = 0; k < m.components(); ++k) {
    cv::Mat e = scatter(m.basis.col(k), 0.0f);
    blur(e);
    gather(e, basis_.col(k));
  }
  values_.resize(n);
}

// The model's triangles that can change the frame, and whether each needs clamping.
void WrinkleLayer::select_triangles() {
  const WrinkleModel& m = *model_;
  const cv::Size cs = m.canonical;
  // Only triangles whose canonical footprint reaches the support can change the frame. A
  // pixel mapped through a triangle samples R within the triangle's bounding box widened by
  // one pixel (bilinear), so that box is the (conservative) footprint: a sliver may hold no
  // canonical pixel centre and still cover pixels of a larger target face.
  cv::Mat active = cv::Mat::zeros(cs, CV_8U);
  for (int p : support_) active.ptr<uchar>(0)[p] = 1;
  cv::Mat sum;
  cv::integral(active, sum, CV_32S);
  const std::vector<cv::Point2f>& mc = m.mesh;
  for (const render::Tri& t : m.triangles) {
    // Clamped to R like sample_bilinear: a footprint outside the image reads its border.
    auto lo = [](float v, int size) { return std::clamp(int(std::floor(v)) - 1, 0, size - 1); };
    auto hi = [](float v, int size) { return std::clamp(int(std::ceil(v)) + 1, 0, size - 1) + 1; };
    const float x0 = std::min({mc[size_t(t[0])].x, mc[size_t(t[1])].x, mc[size_t(t[2])].x});
    const float x1 = std::max({mc[size_t(t[0])].x, mc[size_t(t[1])].x, mc[size_t(t[2])].x});
    const float y0 = std::min({mc[size_t(t[0])].y, mc[size_t(t[1])].y, mc[size_t(t[2])].y});
    const float y1 = std::max({mc[size_t(t[0])].y, mc[size_t(t[1])].y, mc[size_t(t[2])].y});
    const int ax = lo(x0, cs.width), bx = hi(x1, cs.width), ay = lo(y0, cs.height), by = hi(y1, cs.height);
    const int n = sum.at<int>(by, bx) - sum.at<int>(ay, bx) - sum.at<int>(by, ax) + sum.at<int>(ay, ax);
    if (n == 0) continue;
    tris_.push_back(t);
    // Mapped pixel centres lie in the canonical triangle (up to rounding): with a small
    // margin inside [0, size - 1) the bilinear sample needs no clamping.
    const float margin = 0.01f;
    bool inside = true;
    for (int v : t)
      inside = inside && mc[size_t(v)].x >= margin && mc[size_t(v)].y >= margin &&
               mc[size_t(v)].x <= float(cs.width - 1) - margin && mc[size_t(v)].y <= float(cs.height - 1) - margin;
    tri_inside_.push_back(inside);
  }
}

// The mask polygons' vertices per curve and their sample angles.
void WrinkleLayer::prepare_masks() {
  const WrinkleModel& m = *model_;
  for (int c = 0; c < render::kNumCurves; ++c) {
    auto it = mesh_->curves.find(render::kCurves[size_t(c)].name);
    std::vector<int> idx;
    if (it != mesh_->curves.end())
      for (int i : it->second)
        if (i >= 0 && size_t(i) < m.mesh.size()) idx.push_back(i);
    curve_vertices_.push_back(std::move(idx));
  }
  // PolarSpline::sample's angles, so the polygons are wrinkle_mask's to the bit.
  constexpr double kTwoPi = 2 * std::numbers::pi;
  for (int i = 0; i < kMaskSamples; ++i) {
    cos_.push_back(std::cos(kTwoPi * i / kMaskSamples));
    sin_.push_back(std::sin(kTwoPi * i / kMaskSamples));
  }
}

// apply_to_photo's fixed work on the target's rest mesh.
void WrinkleLayer::prepare_photo(const render::FaceModel& target) {
  const WrinkleModel& m = *model_;
  const cv::Size cs = m.canonical;
  // The rest mesh's W pixel by pixel, with its place in R.
  photo_size_ = {target.photo.width, target.photo.height};
  std::vector<cv::Point2f> rest;
  for (const auto& v : target.mesh.vertices) rest.push_back(v.p);
  const cv::Rect box = region(rest, photo_size_);
  struct Sample {
    int pixel;
    float u, v;
  };
  std::vector<Sample> samples;
  for_each_mapped_pixel(rest, m.mesh, tris_, box, [&](int x, int y, float u, float v) {
    if (w_.at<uchar>(y - box.y, x - box.x))
      samples.push_back({y * photo_size_.width + x, std::clamp(u, 0.0f, float(cs.width - 1)), std::clamp(v, 0.0f, float(cs.height - 1))});
  });
  // In memory order, as runs of consecutive pixels: the per-frame loop streams through them.
  std::sort(samples.begin(), samples.end(), [](const Sample& a, const Sample& b) { return a.pixel < b.pixel; });
  for (const Sample& p : samples) {
    if (photo_runs_.empty() || photo_runs_.back().start + photo_runs_.back().count != p.pixel)
      photo_runs_.push_back({p.pixel, 0, photo_u_.size()});
    ++photo_runs_.back().count;
    photo_u_.push_back(p.u);
    photo_v_.push_back(p.v);
  }
  // The runs in as many parts of about equal pixel counts as there are threads.
  const int parts = pool_->threads();
  for (int k = 0; k <= parts; ++k) {
    const size_t first = photo_u_.size() * size_t(k) / size_t(parts);
    photo_parts_.push_back(size_t(std::lower_bound(photo_runs_.begin(), photo_runs_.end(), first,
                                                   [](const PhotoRun& r, size_t at) { return r.first < at; }) -
                                  photo_runs_.begin()));
  }
}

void WrinkleLayer::ratio(const fap::Frame& f) {
  if (opt_.mean_only)
    std::fill(coef_.begin(), coef_.end(), 0.0f);
  else {
    float x[kFapDims];
    model_->norm.apply(fap_vector(f), x);
    svr_.predict(x, coef_.data());
  }
#if defined(FERI_AVX2)
  if (avx2_)
    rebuild_avx2(base_.data(), basis_.data(), size_t(base_.size()), coef_.data(), coef_.size(), values_.data());
  else
#endif
  {
    values_.noalias() = basis_ * Eigen::Map<const Eigen::VectorXf>(coef_.data(), Eigen::Index(coef_.size()));
    values_ += base_;
  }
  float* r = r_.ptr<float>(0);
  const size_t n = support_.size();
  if (opt_.strength != 1.0f)
    for (size_t i = 0; i < n; ++i) r[support_[i]] = std::pow(values_(Eigen::Index(i)), opt_.strength);
  else
    for (size_t i = 0; i < n; ++i) r[support_[i]] = values_(Eigen::Index(i));
}

cv::Rect WrinkleLayer::region(const std::vector<cv::Point2f>& deformed, cv::Size image) {
  // wrinkle_mask (masks.h) of the deformed mesh's curves with the default options, built
  // only inside the outline's box: the same polar splines and polygons, the outline filled
  // and the six feature regions cleared.
  for (size_t c = 0; c < curves_.size(); ++c) {
    curves_[c].clear();
    for (int i : curve_vertices_[c]) curves_[c].push_back(deformed[size_t(i)]);
  }
  cv::Rect box = cv::boundingRect(curves_[0]);
  box.x -= 2;
  box.y -= 2;
  box.width += 4;
  box.height += 4;
  box &= cv::Rect({0, 0}, image);
  w_.create(box.size(), CV_8U);
  w_.setTo(0);
  if (box.empty()) return box;
  for (size_t c = 0; c < curves_.size(); ++c) {
    if (curves_[c].size() < 3) continue;
    const PolarSpline s = PolarSpline::fit(curves_[c]);
    const cv::Point2d o = s.centroid();
    poly_.clear();
    for (int i = 0; i < kMaskSamples; ++i) {
      constexpr double kTwoPi = 2 * std::numbers::pi;
      const double r = s.radius(kTwoPi * i / kMaskSamples);
      const float x = float(o.x + r * cos_[size_t(i)]), y = float(o.y + r * sin_[size_t(i)]);
      poly_.emplace_back(cvRound((x - box.x) * 16), cvRound((y - box.y) * 16));
    }
    const cv::Point* ptr = poly_.data();
    const int np = int(poly_.size());
    cv::fillPoly(w_, &ptr, &np, 1, cv::Scalar(render::kCurves[c].feature_region ? 0 : 255), cv::LINE_8, 4);
  }
  return box;
}


void WrinkleLayer::apply_to_photo(const cv::Mat& photo, cv::Mat& source, const fap::Frame& f) {
  check_photo(photo, source);
  ratio(f);
  multiply_photo(photo, source);
}

void WrinkleLayer::apply_ratio_to_photo(const cv::Mat& photo, cv::Mat& source, const cv::Mat& R) {
  check_photo(photo, source);
  if (R.type() != CV_32F || R.size() != model_->canonical)
    throw std::invalid_argument("wrinkle layer: a ratio image must be CV_32F of the model's canonical size");
  if (opt_.sigma > 0)
    cv::GaussianBlur(R, r_, {0, 0}, opt_.sigma, opt_.sigma, cv::BORDER_REPLICATE);
  else
    R.copyTo(r_);
  multiply_photo(photo, source);
}

void WrinkleLayer::check_photo(const cv::Mat& photo, const cv::Mat& source) const {
  if (photo.type() != CV_8UC3 || photo.size() != photo_size_ || source.size() != photo_size_ || source.type() != CV_8UC3 ||
      !photo.isContinuous() || !source.isContinuous())
    throw std::invalid_argument("wrinkle layer: the photo and its source copy must be the target's 8-bit BGR size");
}

void WrinkleLayer::multiply_photo(const cv::Mat& photo, cv::Mat& source) {
  const cv::Mat& R = r_;
  const float* r0 = R.ptr<float>(0);
  const uchar* in = photo.ptr<uchar>(0);
  uchar* out = source.ptr<uchar>(0);
  // Each part's runs on a thread (disjoint pixels).
  pool_->run(int(photo_parts_.size()) - 1, [&](int k) {
    for (size_t r = photo_parts_[size_t(k)]; r < photo_parts_[size_t(k) + 1]; ++r) {
      const PhotoRun* run = &photo_runs_[r];
      const uchar* p = in + 3 * size_t(run->start);
      uchar* q = out + 3 * size_t(run->start);
      const float* u = photo_u_.data() + run->first;
      const float* v = photo_v_.data() + run->first;
      int i = 0;
#if defined(FERI_AVX2)
      if (avx2_) i = photo_run_avx2(p, q, run->count, r0, R.cols, R.rows, u, v);
#endif
      for (; i < run->count; ++i) multiply_pixel(p + 3 * i, q + 3 * i, render::sample_bilinear(R, u[i], v[i]));
    }
  });
}

render::SourceLayer WrinkleLayer::source_layer() {
  return [this](const cv::Mat& photo, cv::Mat& source, const fap::Frame& f) { apply_to_photo(photo, source, f); };
}

render::SourceLayer make_wrinkle_source_layer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target,
                                              const WrinkleOptions& o) {
  auto l = std::make_shared<WrinkleLayer>(std::move(model), target, o);
  return [l](const cv::Mat& photo, cv::Mat& source, const fap::Frame& f) { l->apply_to_photo(photo, source, f); };
}

void WrinkleLayer::multiply(cv::Mat& bgr, const std::vector<cv::Point2f>& deformed, cv::Rect box, cv::Rect rows) const {
  const cv::Mat& R = r_;
  const float* r0 = R.ptr<float>(0);
  const size_t stride = R.step1();
  // A group of four may run past the span (its extra lanes keep their pixels) but not past
  // the box, whose mask row and frame row it reads.
  const int group_end = box.x + box.width;
  for (size_t t = 0; t < tris_.size(); ++t) {
    const bool inside = tri_inside_[t];
    for_each_mapped_span(deformed, model_->mesh, tris_[t], rows, [&](int y, int x0, int x1, float u, float v, float du,
                                                                      float dv) {
      const uchar* w = w_.ptr<uchar>(y - box.y) - box.x;
      uchar* px = bgr.ptr<uchar>(y);
      // Pixel x maps to (u + (x - x0) du, v + (x - x0) dv).
      int x = x0;
      if (inside) {
#if defined(__SSE2__)
        const __m128 u0 = _mm_set1_ps(u), v0 = _mm_set1_ps(v), dU = _mm_set1_ps(du), dV = _mm_set1_ps(dv);
        const __m128 lane = _mm_setr_ps(0, 1, 2, 3);
        for (; x < x1 && x + 4 <= group_end; x += 4) {
          int wm;
          std::memcpy(&wm, w + x, 4);
          if (wm == 0) continue;  // four pixels outside W
          const int n = x1 - x;
          __m128 k = _mm_add_ps(_mm_set1_ps(float(x - x0)), lane);
          if (n < 4) k = _mm_min_ps(k, _mm_set1_ps(float(x1 - 1 - x0)));  // past the span: the last pixel's place
          multiply4(px + 3 * x, keep_lanes(w + x, n), r0, float(stride), _mm_add_ps(u0, _mm_mul_ps(k, dU)),
                    _mm_add_ps(v0, _mm_mul_ps(k, dV)));
        }
#endif
        for (; x < x1; ++x)
          if (w[x]) multiply_pixel(px + 3 * x, px + 3 * x, bilinear_inside(r0, stride, u + float(x - x0) * du, v + float(x - x0) * dv));
      } else {
        for (; x < x1; ++x)
          if (w[x]) multiply_pixel(px + 3 * x, px + 3 * x, render::sample_bilinear(R, u + float(x - x0) * du, v + float(x - x0) * dv));
      }
    });
  }
}

void WrinkleLayer::apply(cv::Mat& bgr, const std::vector<cv::Point2f>& deformed, const fap::Frame& f) {
  if (deformed.size() != model_->mesh.size()) throw std::invalid_argument("wrinkle layer: deformed mesh size mismatch");
  if (bgr.type() != CV_8UC3) throw std::invalid_argument("wrinkle layer: the frame must be 8-bit BGR");
  // The ratio image (SVR + rebuild) and the target's W are independent: one task each; then
  // the multiply in bands of rows (disjoint pixels).
  cv::Rect box;
  pool_->run(2, [&](int i) {
    if (i == 0)
      ratio(f);
    else
      box = region(deformed, bgr.size());
  });
  if (box.empty()) return;
  const int bands = std::clamp(box.height / 32, 1, 2 * pool_->threads());
  pool_->run(bands, [&](int b) {
    const int y0 = box.y + box.height * b / bands, y1 = box.y + box.height * (b + 1) / bands;
    multiply(bgr, deformed, box, {box.x, y0, box.width, y1 - y0});
  });
}

render::Layer WrinkleLayer::layer() {
  return [this](cv::Mat& bgr, const std::vector<cv::Point2f>& d, const fap::Frame& f) { apply(bgr, d, f); };
}

render::Layer make_wrinkle_layer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target,
                                 const WrinkleOptions& o) {
  auto l = std::make_shared<WrinkleLayer>(std::move(model), target, o);
  return [l](cv::Mat& bgr, const std::vector<cv::Point2f>& d, const fap::Frame& f) { l->apply(bgr, d, f); };
}

}  // namespace feri

namespace feri {
std::shared_ptr<const WrinkleModel> wrinkle_model_option(const std::string& name,
                                                         const std::function<const render::LandmarkDetector&()>& detector) {
  if (name == "default") return default_wrinkle_model(detector());
  return std::make_shared<const WrinkleModel>(load_model(name));
}
}  // namespace feri
