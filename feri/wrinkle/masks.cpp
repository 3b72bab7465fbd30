#include "feri/wrinkle/masks.h"

#include <opencv2/imgproc.hpp>

namespace feri {
namespace {

// Fills the polar spline of a curve (sub-pixel vertices, 4 fractional bits).
void fill_curve(cv::Mat& m, const std::vector<cv::Point2f>& pts, int samples, cv::Point offset) {
  if (pts.size() < 3) return;
  const PolarSpline s = PolarSpline::fit(pts);
  std::vector<cv::Point> poly;
  poly.reserve(size_t(samples));
  for (const cv::Point2f& p : s.sample(samples))
    poly.emplace_back(cvRound((p.x - offset.x) * 16), cvRound((p.y - offset.y) * 16));
  const cv::Point* ptr = poly.data();
  const int n = int(poly.size());
  cv::fillPoly(m, &ptr, &n, 1, cv::Scalar(255), cv::LINE_8, 4);
}

}  // namespace

CurvePoints mesh_curves(const render::Mesh& mesh, std::span<const cv::Point2f> v) {
  CurvePoints out;
  for (int c = 0; c < render::kNumCurves; ++c) {
    auto it = mesh.curves.find(render::kCurves[size_t(c)].name);
    if (it == mesh.curves.end()) continue;
    for (int i : it->second)
      if (i >= 0 && size_t(i) < v.size()) out[size_t(c)].push_back(v[size_t(i)]);
  }
  return out;
}

CurvePoints transform_curves(const CurvePoints& c, const cv::Matx23d& m) {
  CurvePoints out;
  for (size_t k = 0; k < c.size(); ++k) {
    out[k].reserve(c[k].size());
    for (const cv::Point2f& p : c[k])
      out[k].emplace_back(float(m(0, 0) * p.x + m(0, 1) * p.y + m(0, 2)), float(m(1, 0) * p.x + m(1, 1) * p.y + m(1, 2)));
  }
  return out;
}

Masks make_masks(const CurvePoints& curves, cv::Size size, const MaskOptions& o) {
  Masks m;
  m.F = cv::Mat::zeros(size, CV_8U);
  m.S = cv::Mat::zeros(size, CV_8U);
  fill_curve(m.F, curves[0], o.samples, {0, 0});
  if (o.outline_margin > 0)
    cv::erode(m.F, m.F, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.outline_margin + 1, 2 * o.outline_margin + 1}));
  for (size_t c = 0; c < curves.size(); ++c)
    if (render::kCurves[c].feature_region) fill_curve(m.S, curves[c], o.samples, {0, 0});
  if (o.feature_margin > 0)
    cv::dilate(m.S, m.S, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.feature_margin + 1, 2 * o.feature_margin + 1}));
  cv::Mat notS;
  cv::bitwise_not(m.S, notS);
  cv::bitwise_and(m.F, notS, m.W);
  return m;
}

void wrinkle_mask(const CurvePoints& curves, cv::Size size, cv::Rect roi, cv::Mat& w, const MaskOptions& o) {
  roi &= cv::Rect({0, 0}, size);
  if (w.size() != size || w.type() != CV_8U) w.create(size, CV_8U);
  w.setTo(0);
  if (roi.empty()) return;
  cv::Mat r = w(roi);
  fill_curve(r, curves[0], o.samples, roi.tl());
  cv::Mat s = cv::Mat::zeros(roi.size(), CV_8U);
  for (size_t c = 0; c < curves.size(); ++c)
    if (render::kCurves[c].feature_region) fill_curve(s, curves[c], o.samples, roi.tl());
  if (o.feature_margin > 0)
    cv::dilate(s, s, cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * o.feature_margin + 1, 2 * o.feature_margin + 1}));
  r.setTo(0, s);
}

}  // namespace feri
