#include "feri/wrinkle/ratio_image.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>

#include "render/bilinear.h"
#include "render/tps.h"

namespace feri {

cv::Matx23d canonical_transform(const CurvePoints& ref, cv::Size size, int margin) {
  if (ref[0].size() < 3) throw std::invalid_argument("canonical frame: the reference outline has fewer than 3 points");
  const std::vector<cv::Point2f> poly = PolarSpline::fit(ref[0]).sample(256);
  const cv::Rect2f b = cv::boundingRect(poly);
  const double s = std::min((size.width - 2.0 * margin) / std::max(1.0f, b.width),
                            (size.height - 2.0 * margin) / std::max(1.0f, b.height));
  const double cx = b.x + b.width / 2.0, cy = b.y + b.height / 2.0;
  return {s, 0, (size.width - 1) / 2.0 - s * cx, 0, s, (size.height - 1) / 2.0 - s * cy};
}

namespace {

// Points per curve for the alignment, in render::kCurves order: outline, brows, eyes, nose, mouth.
constexpr int kControlSamples[render::kNumCurves] = {32, 12, 12, 12, 12, 12, 16};
constexpr float kKernelScale = 0.01f;  // canonical pixels to kernel units (conditioning)

float tps_kernel(cv::Point2f a, cv::Point2f b) {
  return render::tps_kernel((a.x - b.x) * kKernelScale, (a.y - b.y) * kKernelScale);
}

std::vector<cv::Point2f> control_points(const CurvePoints& c) {
  std::vector<cv::Point2f> out;
  for (size_t k = 0; k < c.size(); ++k) {
    if (c[k].size() < 3) throw std::invalid_argument("ratio images: a curve has fewer than 3 points");
    const std::vector<cv::Point2f> s = PolarSpline::fit(c[k]).sample(kControlSamples[k]);
    out.insert(out.end(), s.begin(), s.end());
  }
  return out;
}

// Luminance, CV_32F 0..255.
cv::Mat luma(const cv::Mat& bgr) {
  cv::Mat g, f;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  g.convertTo(f, CV_32F);
  return f;
}

// The map taking each pixel of rect (in the coordinates of m's source) through m.
void affine_map(const cv::Matx23d& m, cv::Rect rect, cv::Mat& mx, cv::Mat& my) {
  mx.create(rect.size(), CV_32F), my.create(rect.size(), CV_32F);
  for (int y = 0; y < rect.height; ++y)
    for (int x = 0; x < rect.width; ++x) {
      const cv::Point2f p = apply(m, cv::Point2f(float(x + rect.x), float(y + rect.y)));
      mx.at<float>(y, x) = p.x, my.at<float>(y, x) = p.y;
    }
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

RatioExtractor::RatioExtractor(const cv::Mat& ref_bgr, const CurvePoints& ref_curves, std::vector<cv::Point2f> ref_mesh,
                               std::vector<render::Tri> tris, const RatioOptions& o)
    : opt_(o), tris_(std::move(tris)) {
  if (ref_bgr.empty() || ref_bgr.type() != CV_8UC3) throw std::invalid_argument("ratio images: the reference frame must be 8-bit BGR");
  canon_ = canonical_transform(ref_curves, o.canonical);
  const double scale = std::sqrt(std::abs(canon_(0, 0) * canon_(1, 1) - canon_(0, 1) * canon_(1, 0)));
  sigma_ = o.prefilter / scale;
  {
    // The canonical rectangle's preimage, grown by the filter's reach.
    const cv::Matx23d inv = invert(canon_);
    std::vector<cv::Point2f> corners;
    for (cv::Point2f c : {cv::Point2f(0, 0), cv::Point2f(float(o.canonical.width), 0),
                          cv::Point2f(0, float(o.canonical.height)), cv::Point2f(float(o.canonical.width), float(o.canonical.height))})
      corners.push_back(apply(inv, c));
    const int reach = int(std::ceil(3 * sigma_)) + 2;
    cv::Rect r = cv::boundingRect(corners);
    r.x -= reach, r.y -= reach, r.width += 2 * reach, r.height += 2 * reach;
    roi_ = r & cv::Rect(0, 0, ref_bgr.cols, ref_bgr.rows);
    if (roi_.empty()) throw std::invalid_argument("ratio images: the reference face lies outside the reference frame");
  }
  roi_to_canon_ = compose(canon_, cv::Matx23d(1, 0, roi_.x, 0, 1, roi_.y));
  mesh_c_.reserve(ref_mesh.size());
  for (const cv::Point2f& p : ref_mesh) {
    mesh_c_.push_back(apply(canon_, p));
    mesh_roi_.push_back(p - cv::Point2f(roi_.tl()));
  }
  MaskOptions mo;
  mo.feature_margin = o.feature_margin;
  mo.outline_margin = o.outline_margin;
  masks_r_ = make_masks(transform_curves(ref_curves, canon_), o.canonical, mo);
  shrink(luma(ref_bgr(roi_)), luma_r_);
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
  if (o.flow_sigma > 0 && o.flow_iterations > 0) cv::GaussianBlur(flow_weight_, flow_norm_, {0, 0}, o.flow_sigma);
}

void RatioExtractor::shrink(const cv::Mat& roi_luma, cv::Mat& out) const {
  cv::Mat f = roi_luma;
  if (sigma_ > 0.3) cv::GaussianBlur(roi_luma, f, {0, 0}, sigma_, sigma_, cv::BORDER_REPLICATE);
  cv::warpAffine(f, out, cv::Mat(roi_to_canon_), opt_.canonical, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
}

void RatioExtractor::pull_back(const cv::Mat& gray, const cv::Mat& mx, const cv::Mat& my, cv::Mat& out) const {
  cv::Mat pulled;
  cv::remap(gray, pulled, mx, my, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  shrink(pulled, out);
}

namespace {

// Each roi pixel's place in the frame, from every canonical pixel's place q in the frame's
// canonical coordinates (minv: those to frame pixels).
void roi_map(const cv::Mat& qx, const cv::Mat& qy, const cv::Matx23d& roi_to_canon, cv::Size roi, const cv::Matx23d& minv,
             cv::Mat& mx, cv::Mat& my) {
  cv::Mat ux, uy;
  cv::warpAffine(qx, ux, cv::Mat(roi_to_canon), roi, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  cv::warpAffine(qy, uy, cv::Mat(roi_to_canon), roi, cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_REPLICATE);
  mx = ux * minv(0, 0) + uy * minv(0, 1) + minv(0, 2);
  my = ux * minv(1, 0) + uy * minv(1, 1) + minv(1, 2);
}

}  // namespace

void RatioExtractor::align(const CurvePoints& curves, const cv::Mat& gray, const cv::Matx23d& minv, cv::Mat& qx,
                           cv::Mat& qy) const {
  const std::vector<cv::Point2f> e = control_points(curves);
  Eigen::MatrixX2f d(Eigen::Index(e.size()), 2);
  for (size_t a = 0; a < e.size(); ++a) d(Eigen::Index(a), 0) = e[a].x - controls_r_[a].x, d(Eigen::Index(a), 1) = e[a].y - controls_r_[a].y;
  Eigen::MatrixX2f moved = rows_ * d;  // column-major: x then y displacements, pixels in row order
  const cv::Size cs = opt_.canonical;
  const cv::Mat dx(cs, CV_32F, moved.col(0).data()), dy(cs, CV_32F, moved.col(1).data());
  // The refinement f: reference pixel x sits at x + f(x) in the frame aligned by the curves,
  // so in the frame's canonical coordinates at q = p + D(p), p = x + f(x).
  cv::Mat fx = cv::Mat::zeros(cs, CV_32F), fy = cv::Mat::zeros(cs, CV_32F);
  qx.create(cs, CV_32F), qy.create(cs, CV_32F);
  const auto place = [&] {
    for (int y = 0; y < cs.height; ++y)
      for (int x = 0; x < cs.width; ++x) {
        const float ux = float(x) + fx.at<float>(y, x), uy = float(y) + fy.at<float>(y, x);
        qx.at<float>(y, x) = ux + render::sample_bilinear(dx, ux, uy);
        qy.at<float>(y, x) = uy + render::sample_bilinear(dy, ux, uy);
      }
  };
  place();
  cv::Mat mx, my, a, r, shading, ref8, a8, flow, num, inc, ch[2];
  for (int it = 0; it < opt_.flow_iterations && opt_.flow_sigma > 0; ++it) {
    // The frame as aligned so far, sampled as the ratio will be.
    roi_map(qx, qy, roi_to_canon_, roi_.size(), minv, mx, my);
    pull_back(gray, mx, my, a);
    cv::divide(a, luma_r_, r);
    r = cv::min(cv::max(r, opt_.min_ratio), opt_.max_ratio);
    r.setTo(1.0f, (a < dark_) | (luma_r_ < dark_) | (masks_r_.W == 0));
    // The shading found so far (R, smoothed) put onto the reference: brightness constancy
    // then holds for the wrinkles too, and the flow sees only the texture's remaining shift.
    // Without it the flow takes the wrinkles' shading for motion and moves the texture
    // onto them.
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
    place();
  }
}

// R from the frame's luminance sampled at the canonical pixels (le) and the reference's, on
// W_R where `in_frame` says the pixel's skin is in the frame's W_E.
template <class InFrame>
void RatioExtractor::divide(const cv::Mat& le, InFrame&& in_frame, cv::Mat& R) const {
  R.create(opt_.canonical, CV_32F);
  R.setTo(1.0f);
  for (int y = 0; y < R.rows; ++y) {
    const uchar* wr = masks_r_.W.ptr<uchar>(y);
    const float* yr = luma_r_.ptr<float>(y);
    const float* ye = le.ptr<float>(y);
    float* r = R.ptr<float>(y);
    for (int x = 0; x < R.cols; ++x)
      if (wr[x] && yr[x] >= dark_ && ye[x] >= dark_ && in_frame(x, y)) r[x] = std::clamp(ye[x] / yr[x], opt_.min_ratio, opt_.max_ratio);
  }
}

void RatioExtractor::feri(const cv::Mat& bgr, const cv::Matx23d& to_ref, const CurvePoints& curves, cv::Mat& R) const {
  const cv::Matx23d m = compose(canon_, to_ref), minv = invert(m);
  const cv::Mat gray = luma(bgr);
  MaskOptions mo;
  mo.feature_margin = opt_.feature_margin;
  mo.outline_margin = opt_.outline_margin;
  const CurvePoints ce = transform_curves(curves, m);
  const Masks me = make_masks(ce, opt_.canonical, mo);
  cv::Mat mx, my, le;
  if (!opt_.align) {  // the stabilised frame as it is
    affine_map(invert(to_ref), roi_, mx, my);
    pull_back(gray, mx, my, le);
    divide(le, [&](int x, int y) { return me.W.at<uchar>(y, x) != 0; }, R);
    return;
  }
  // Each W_R pixel against the frame's luminance where the curves (and the flow) say its skin went.
  cv::Mat qx, qy;
  align(ce, gray, minv, qx, qy);
  roi_map(qx, qy, roi_to_canon_, roi_.size(), minv, mx, my);
  pull_back(gray, mx, my, le);
  divide(le, [&](int x, int y) {
    const int u = cvRound(qx.at<float>(y, x)), v = cvRound(qy.at<float>(y, x));
    return u >= 0 && v >= 0 && u < me.W.cols && v < me.W.rows && me.W.at<uchar>(v, u) != 0;
  }, R);
}

void RatioExtractor::eri(const cv::Mat& bgr, const cv::Matx23d& to_ref, std::span<const cv::Point2f> mesh, cv::Mat& R) const {
  if (mesh.size() != mesh_c_.size()) throw std::invalid_argument("ERI: the frame's mesh has a different vertex count");
  // The frame's mesh is in frame pixels: each reference pixel maps by its triangle straight
  // onto the frame; outside the mesh (the filter's reach beyond the outline) by the pose.
  cv::Mat mx, my, le;
  affine_map(invert(to_ref), roi_, mx, my);
  for_each_mapped_pixel(mesh_roi_, mesh, tris_, cv::Rect({0, 0}, roi_.size()), [&](int x, int y, float u, float v) {
    mx.at<float>(y, x) = u, my.at<float>(y, x) = v;
  });
  pull_back(luma(bgr), mx, my, le);
  divide(le, [](int, int) { return true; }, R);
}

}  // namespace feri
