#include "feri/ratio_image.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>

namespace feri {

cv::Matx23d canonical_transform(const FeatureCurves& ref, cv::Size size, int margin) {
  if (ref[0].size() < 3) throw std::invalid_argument("canonical frame: the reference outline has fewer than 3 points");
  const std::vector<cv::Point2f> poly = PolarSpline::fit(ref[0]).sample(256);
  const cv::Rect2f b = cv::boundingRect(poly);
  const double s = std::min((size.width - 2.0 * margin) / std::max(1.0f, b.width),
                            (size.height - 2.0 * margin) / std::max(1.0f, b.height));
  const double cx = b.x + b.width / 2.0, cy = b.y + b.height / 2.0;
  return {s, 0, (size.width - 1) / 2.0 - s * cx, 0, s, (size.height - 1) / 2.0 - s * cy};
}

namespace {

// Points per curve for the alignment, in kCurveNames order: outline, brows, eyes, nose, mouth.
constexpr int kControlSamples[7] = {32, 12, 12, 12, 12, 12, 16};
constexpr float kKernelScale = 0.01f;  // canonical pixels to kernel units (conditioning)

float tps_kernel(cv::Point2f a, cv::Point2f b) {
  const float dx = (a.x - b.x) * kKernelScale, dy = (a.y - b.y) * kKernelScale, r2 = dx * dx + dy * dy;
  return r2 > 0 ? 0.5f * r2 * std::log(r2) : 0.0f;
}

std::vector<cv::Point2f> control_points(const FeatureCurves& c) {
  std::vector<cv::Point2f> out;
  for (size_t k = 0; k < c.size(); ++k) {
    if (c[k].size() < 3) throw std::invalid_argument("ratio images: a curve has fewer than 3 points");
    const std::vector<cv::Point2f> s = PolarSpline::fit(c[k]).sample(kControlSamples[k]);
    out.insert(out.end(), s.begin(), s.end());
  }
  return out;
}

}  // namespace

cv::Matx23d compose(const cv::Matx23d& b, const cv::Matx23d& a) {
  cv::Matx33d A(a(0, 0), a(0, 1), a(0, 2), a(1, 0), a(1, 1), a(1, 2), 0, 0, 1);
  cv::Matx33d B(b(0, 0), b(0, 1), b(0, 2), b(1, 0), b(1, 1), b(1, 2), 0, 0, 1);
  cv::Matx33d c = B * A;
  return {c(0, 0), c(0, 1), c(0, 2), c(1, 0), c(1, 1), c(1, 2)};
}

cv::Matx23d invert(const cv::Matx23d& m) {
  cv::Mat inv;
  cv::invertAffineTransform(cv::Mat(m), inv);
  return cv::Matx23d(inv);
}

cv::Point2f apply(const cv::Matx23d& m, cv::Point2f p) {
  return {float(m(0, 0) * p.x + m(0, 1) * p.y + m(0, 2)), float(m(1, 0) * p.x + m(1, 1) * p.y + m(1, 2))};
}

RatioExtractor::RatioExtractor(const cv::Mat& ref_bgr, const FeatureCurves& ref_curves, std::vector<cv::Point2f> ref_mesh,
                               std::vector<render::Tri> tris, const RatioOptions& o)
    : opt_(o), tris_(std::move(tris)) {
  if (ref_bgr.empty() || ref_bgr.type() != CV_8UC3) throw std::invalid_argument("ratio images: the reference frame must be 8-bit BGR");
  canon_ = canonical_transform(ref_curves, o.canonical);
  mesh_c_.reserve(ref_mesh.size());
  for (const cv::Point2f& p : ref_mesh) mesh_c_.push_back(apply(canon_, p));
  MaskOptions mo;
  mo.feature_margin = o.feature_margin;
  mo.outline_margin = o.outline_margin;
  masks_r_ = make_masks(transform_curves(ref_curves, canon_), o.canonical, mo);
  {
    cv::Mat f;
    prefiltered_luma(ref_bgr, canon_, f);
    cv::warpAffine(f, luma_r_, cv::Mat(canon_), o.canonical, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  }
  // The dark guard, relative to the reference's typical skin: a ratio's noise (grain,
  // quantisation, the texture's resampling) grows as 1 / Y.
  std::vector<float> skin;
  for (int y = 0; y < luma_r_.rows; ++y)
    for (int x = 0; x < luma_r_.cols; ++x)
      if (masks_r_.W.at<uchar>(y, x)) skin.push_back(luma_r_.at<float>(y, x));
  dark_ = o.dark;
  if (!skin.empty()) {
    std::nth_element(skin.begin(), skin.begin() + std::ptrdiff_t(skin.size() / 2), skin.end());
    dark_ = std::max(dark_, o.dark_relative * skin[skin.size() / 2]);
  }
  if (!o.align) return;

  // The thin-plate spline from the reference's control points, solved once: per frame the
  // pixel displacements are rows_ * solve_ * (control displacements).
  controls_r_ = control_points(transform_curves(ref_curves, canon_));
  const Eigen::Index n = Eigen::Index(controls_r_.size());
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n + 3, n + 3);
  for (Eigen::Index a = 0; a < n; ++a) {
    for (Eigen::Index b = 0; b < n; ++b) L(a, b) = tps_kernel(controls_r_[size_t(a)], controls_r_[size_t(b)]);
    L(a, a) += 1e-4;  // a little smoothing: tracked curves jitter
    const cv::Point2f p = controls_r_[size_t(a)] * kKernelScale;
    L(a, n) = L(n, a) = 1, L(a, n + 1) = L(n + 1, a) = p.x, L(a, n + 2) = L(n + 2, a) = p.y;
  }
  solve_ = L.inverse().leftCols(n).cast<float>();  // (n + 3) x n: coefficients per unit displacement
  for (int y = 0; y < o.canonical.height; ++y)
    for (int x = 0; x < o.canonical.width; ++x)
      if (masks_r_.W.at<uchar>(y, x)) w_pixels_.push_back(y * o.canonical.width + x);
  // The spline at every canonical pixel: the flow refinement sees the whole aligned frame.
  const int np = o.canonical.area();
  rows_.resize(np, n + 3);
  for (int i = 0; i < np; ++i) {
    const cv::Point2f p(float(i % o.canonical.width), float(i / o.canonical.width));
    for (Eigen::Index a = 0; a < n; ++a) rows_(i, a) = tps_kernel(p, controls_r_[size_t(a)]);
    rows_(i, n) = 1, rows_(i, n + 1) = p.x * kKernelScale, rows_(i, n + 2) = p.y * kKernelScale;
  }
  rows_ = rows_ * solve_;  // pixels x n: each pixel's displacement per control displacement
  masks_r_.W.convertTo(flow_weight_, CV_32F, 1.0 / 255);
  grid_x_.create(o.canonical, CV_32F), grid_y_.create(o.canonical, CV_32F);
  for (int y = 0; y < o.canonical.height; ++y)
    for (int x = 0; x < o.canonical.width; ++x) grid_x_.at<float>(y, x) = float(x), grid_y_.at<float>(y, x) = float(y);
  if (o.flow_sigma > 0 && o.flow_iterations > 0) cv::GaussianBlur(flow_weight_, flow_norm_, {0, 0}, o.flow_sigma);
}

void RatioExtractor::align(const FeatureCurves& curves, const cv::Mat& full, const cv::Matx23d& minv,
                           std::vector<cv::Point2f>& where) const {
  const std::vector<cv::Point2f> e = control_points(curves);
  Eigen::MatrixX2f d(Eigen::Index(e.size()), 2);
  for (size_t a = 0; a < e.size(); ++a) d(Eigen::Index(a), 0) = e[a].x - controls_r_[a].x, d(Eigen::Index(a), 1) = e[a].y - controls_r_[a].y;
  Eigen::MatrixX2f moved = rows_ * d;  // column-major: x then y displacements, pixels in row order
  const cv::Size cs = opt_.canonical;
  const cv::Mat dx(cs, CV_32F, moved.col(0).data()), dy(cs, CV_32F, moved.col(1).data());
  // The refinement f: reference pixel x sits at x + f(x) in the frame aligned by the curves,
  // so in the frame's canonical coordinates at p + D(p), p = x + f(x).
  cv::Mat fx = cv::Mat::zeros(cs, CV_32F), fy = cv::Mat::zeros(cs, CV_32F);
  cv::Mat a, r, shading, ref8, a8, flow, num, inc, ch[2], px, py, qx, qy, mx, my;
  for (int it = 0; it < opt_.flow_iterations && opt_.flow_sigma > 0; ++it) {
    // The frame aligned by the curves and the flow so far (cv::remap: this image only steers
    // the flow; the ratios below are sampled in floating point).
    px = grid_x_ + fx, py = grid_y_ + fy;
    cv::remap(dx, qx, px, py, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::remap(dy, qy, px, py, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    qx += px, qy += py;
    mx = qx * minv(0, 0) + qy * minv(0, 1) + minv(0, 2);
    my = qx * minv(1, 0) + qy * minv(1, 1) + minv(1, 2);
    cv::remap(full, a, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::divide(a, luma_r_, r);
    r = cv::min(cv::max(r, opt_.min_ratio), opt_.max_ratio);
    r.setTo(1.0f, (a < dark_) | (luma_r_ < dark_) | (masks_r_.W == 0));
    // The shading found so far (R, smoothed) put onto the reference: brightness constancy
    // then holds for the wrinkles too, and the flow sees only the texture's remaining shift.
    // Without it the flow moves the texture onto the wrinkles (measured on the synthetic
    // performer at 2% motion: corr(predicted, truth) 0.96 without flow, 0.78 with the raw
    // flow, 0.91 with the shading put on).
    cv::GaussianBlur(r, shading, {0, 0}, opt_.flow_shading_sigma);
    cv::Mat(luma_r_.mul(shading)).convertTo(ref8, CV_8U);
    a.convertTo(a8, CV_8U);
    cv::calcOpticalFlowFarneback(ref8, a8, flow, 0.5, 2, 9, 2, 5, 1.1, 0);
    // Smoothed over W_R only (normalised convolution): the features change shape, and a flow
    // as fine as the wrinkles would explain them away as motion.
    cv::split(flow, ch);
    for (int k = 0; k < 2; ++k) {
      cv::GaussianBlur(ch[k].mul(flow_weight_), num, {0, 0}, opt_.flow_sigma);
      cv::divide(num, cv::max(flow_norm_, 1e-3), inc);
      (k == 0 ? fx : fy) += inc;  // increments of a fraction of a pixel: adding composes them
    }
  }
  where.resize(w_pixels_.size());
  for (size_t i = 0; i < w_pixels_.size(); ++i) {
    const int x = w_pixels_[i] % cs.width, y = w_pixels_[i] / cs.width;
    const float ux = float(x) + fx.at<float>(y, x), uy = float(y) + fy.at<float>(y, x);
    where[i] = {ux + sample_bilinear(dx, ux, uy), uy + sample_bilinear(dy, ux, uy)};
  }
}

void RatioExtractor::prefiltered_luma(const cv::Mat& bgr, const cv::Matx23d& m, cv::Mat& out) const {
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(out, CV_32F);
  const double scale = std::sqrt(std::abs(m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0)));
  if (scale < 0.8) cv::GaussianBlur(out, out, {0, 0}, 0.45 / scale);  // anti-aliasing before shrinking
}

// Both extractions sample the frame once, at full resolution, where a canonical pixel's skin
// is, as the reference was sampled: resampling the frame in the canonical frame first blurs
// its texture more than the reference's, and every texture edge shows in R (measured on the
// synthetic performer under full motion: the exact-mesh ERI's correlation with the truth
// 0.48 -> 0.71; the relative dark guard then takes it to 0.85, the grace_hopper hat's dark
// weave being the rest).
void RatioExtractor::feri(const cv::Mat& bgr, const cv::Matx23d& to_ref, const FeatureCurves& curves, cv::Mat& R) const {
  const cv::Matx23d m = compose(canon_, to_ref);
  cv::Mat full;
  prefiltered_luma(bgr, m, full);
  MaskOptions mo;
  mo.feature_margin = opt_.feature_margin;
  mo.outline_margin = opt_.outline_margin;
  const FeatureCurves ce = transform_curves(curves, m);
  const Masks me = make_masks(ce, opt_.canonical, mo);
  R.create(opt_.canonical, CV_32F);
  if (opt_.align) {
    // Each W_R pixel against the frame's luminance where the curves (and the flow) say its skin went.
    const cv::Matx23d minv = invert(m);
    std::vector<cv::Point2f> where;
    align(ce, full, minv, where);
    R.setTo(1.0f);
    float* r = R.ptr<float>(0);
    const float* yr = luma_r_.ptr<float>(0);
    for (size_t i = 0; i < w_pixels_.size(); ++i) {
      const cv::Point2f q = where[i];
      const int qx = cvRound(q.x), qy = cvRound(q.y);
      if (qx < 0 || qy < 0 || qx >= R.cols || qy >= R.rows || !me.W.at<uchar>(qy, qx)) continue;
      const cv::Point2f f = apply(minv, q);
      const float ye = sample_bilinear(full, f.x, f.y), y0 = yr[w_pixels_[i]];
      if (y0 >= dark_ && ye >= dark_) r[w_pixels_[i]] = std::clamp(ye / y0, opt_.min_ratio, opt_.max_ratio);
    }
    return;
  }
  cv::Mat luma;
  cv::warpAffine(full, luma, cv::Mat(m), opt_.canonical, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  for (int y = 0; y < R.rows; ++y) {
    const uchar* wr = masks_r_.W.ptr<uchar>(y);
    const uchar* we = me.W.ptr<uchar>(y);
    const float* yr = luma_r_.ptr<float>(y);
    const float* ye = luma.ptr<float>(y);
    float* r = R.ptr<float>(y);
    for (int x = 0; x < R.cols; ++x) {
      float v = 1.0f;
      if (wr[x] && we[x] && yr[x] >= dark_ && ye[x] >= dark_) v = std::clamp(ye[x] / yr[x], opt_.min_ratio, opt_.max_ratio);
      r[x] = v;
    }
  }
}

void RatioExtractor::eri(const cv::Mat& bgr, const cv::Matx23d& to_ref, std::span<const cv::Point2f> mesh, cv::Mat& R) const {
  if (mesh.size() != mesh_c_.size()) throw std::invalid_argument("ERI: the frame's mesh has a different vertex count");
  // The frame's mesh is in frame pixels: each canonical pixel maps by its triangle straight
  // onto the frame (to_ref and the canonical map are similarities, so nothing is lost).
  cv::Mat full;
  prefiltered_luma(bgr, compose(canon_, to_ref), full);
  R.create(opt_.canonical, CV_32F);
  R.setTo(1.0f);
  const cv::Mat& W = masks_r_.W;
  for_each_mapped_pixel(mesh_c_, mesh, tris_, cv::Rect({0, 0}, opt_.canonical), [&](int x, int y, float u, float v) {
    if (!W.at<uchar>(y, x)) return;
    const float yr = luma_r_.at<float>(y, x), ye = sample_bilinear(full, u, v);
    if (yr >= dark_ && ye >= dark_) R.at<float>(y, x) = std::clamp(ye / yr, opt_.min_ratio, opt_.max_ratio);
  });
}

}  // namespace feri
