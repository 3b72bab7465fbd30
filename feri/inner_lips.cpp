// The inner lip edges from colour (feri/track.h: refine_inner_lips).
//
// dlib's shape predictor places the inner lip middles poorly on an opening mouth: on the
// rendered default face it follows the teeth and the jaw rather than the lips (landmark r
// 0.46-0.95 against the renderer's vertices, slopes 0.3-0.76), and the flow breaks over the
// cavity. The lips themselves are easy to see: between the outer lip points (which dlib and
// the flow track well), each column of an open mouth runs lip, then teeth or cavity, then
// lip again. The lip colour is sampled on the lips' outer halves of that same column, so
// it follows the lighting and the person; the inner edges are where the colour leaves it.
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "feri/track.h"

namespace feri {
namespace {

// The columns: {outer upper, inner upper, inner lower, outer lower} landmarks (iBUG).
constexpr int kColumns[3][4] = {{50, 61, 67, 58}, {51, 62, 66, 57}, {52, 63, 65, 56}};
constexpr float kStep = 0.25f;     // profile sampling, pixels
constexpr float kThreshold = 3.f;  // colour distance (lip standard deviations) that is not lip
constexpr float kMinSigma = 4.f;   // YCrCb levels: the floor of the lip colour's spread

// Bilinear sample of a CV_32FC3 image, the mean of the columns x-1, x, x+1 (the lip line's
// texture and the codec's noise averaged a little across).
cv::Vec3f sample(const cv::Mat& img, float x, float y) {
  cv::Vec3f sum(0, 0, 0);
  const float ys = std::clamp(y, 0.f, float(img.rows - 1));
  const int y0 = int(ys), y1 = std::min(y0 + 1, img.rows - 1);
  const float fy = ys - float(y0);
  for (int dx = -1; dx <= 1; ++dx) {
    const float xs = std::clamp(x + float(dx), 0.f, float(img.cols - 1));
    const int x0 = int(xs), x1 = std::min(x0 + 1, img.cols - 1);
    const float fx = xs - float(x0);
    const cv::Vec3f top = img.at<cv::Vec3f>(y0, x0) * (1 - fx) + img.at<cv::Vec3f>(y0, x1) * fx;
    const cv::Vec3f bottom = img.at<cv::Vec3f>(y1, x0) * (1 - fx) + img.at<cv::Vec3f>(y1, x1) * fx;
    sum += top * (1 - fy) + bottom * fy;
  }
  return sum / 3.f;
}

}  // namespace

InnerLipEdges inner_lip_edges(const cv::Mat& ycc, float x, float outer_up, float inner_up, float inner_low, float outer_low) {
  InnerLipEdges e;
  if (!(outer_low - outer_up > 4 * kStep)) return e;
  // The lips' colour: their outer 20-50% on this column (the outer points are reliable, the
  // inner guesses may be off by a few pixels, so the samples stay near the outer ones).
  cv::Vec3f mu(0, 0, 0), var(0, 0, 0);
  std::vector<cv::Vec3f> lip;
  for (float f = 0.2f; f <= 0.5f + 1e-3f; f += 0.1f) {
    lip.push_back(sample(ycc, x, outer_up + (inner_up - outer_up) * f));
    lip.push_back(sample(ycc, x, outer_low + (inner_low - outer_low) * f));
  }
  for (const cv::Vec3f& c : lip) mu += c;
  mu /= float(lip.size());
  for (const cv::Vec3f& c : lip)
    for (int k = 0; k < 3; ++k) var[k] += (c[k] - mu[k]) * (c[k] - mu[k]);
  for (int k = 0; k < 3; ++k) var[k] = std::max(var[k] / float(lip.size()), kMinSigma * kMinSigma);
  // The colour distance along the column, from the middle of the upper lip to the middle of
  // the lower one.
  const float y0 = outer_up + 0.5f * (inner_up - outer_up), y1 = outer_low + 0.5f * (inner_low - outer_low);
  std::vector<float> d;
  for (float y = y0; y <= y1; y += kStep) {
    const cv::Vec3f c = sample(ycc, x, y);
    float s = 0;
    for (int k = 0; k < 3; ++k) s += (c[k] - mu[k]) * (c[k] - mu[k]) / var[k];
    d.push_back(std::sqrt(s / 3));
  }
  const int n = int(d.size());
  int a = 0, b = n - 1;
  while (a < n && d[size_t(a)] <= kThreshold) ++a;
  while (b >= 0 && d[size_t(b)] <= kThreshold) --b;
  if (a >= n) return e;  // lip all the way: the mouth is closed on this column
  // Sub-sample crossing of the threshold between sample i (lip) and j (not lip).
  auto crossing = [&](int i, int j) {
    if (i < 0 || i >= n) return float(j);
    const float di = d[size_t(i)], dj = d[size_t(j)];
    return float(i) + float(j - i) * (kThreshold - di) / std::max(1e-6f, dj - di);
  };
  e.open = true;
  e.upper = y0 + kStep * crossing(a - 1, a);
  e.lower = y0 + kStep * crossing(b + 1, b);
  return e;
}

void refine_inner_lips(const cv::Mat& bgr, std::vector<cv::Point2f>& lm) {
  if (lm.size() != size_t(render::kNumLandmarks) || bgr.empty()) return;
  // The mouth's box, with a margin for the 3-pixel columns and the bilinear samples.
  std::vector<cv::Point2f> mouth(lm.begin() + 48, lm.begin() + 68);
  cv::Rect box = cv::boundingRect(mouth);
  box.x -= 3, box.y -= 3, box.width += 6, box.height += 6;
  box &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (box.width < 8 || box.height < 4) return;
  cv::Mat ycc;
  cv::cvtColor(bgr(box), ycc, cv::COLOR_BGR2YCrCb);
  ycc.convertTo(ycc, CV_32F);
  const cv::Point2f o(float(box.x), float(box.y));
  for (const auto& c : kColumns) {
    cv::Point2f& up = lm[size_t(c[1])];
    cv::Point2f& low = lm[size_t(c[2])];
    const float x = 0.5f * (up.x + low.x) - o.x;
    const InnerLipEdges e = inner_lip_edges(ycc, x, lm[size_t(c[0])].y - o.y, up.y - o.y, low.y - o.y, lm[size_t(c[3])].y - o.y);
    if (e.open) {
      up.y = e.upper + o.y, low.y = e.lower + o.y;
    } else {
      // Closed: both inner points lie on the line where the lips meet.
      up.y = low.y = 0.5f * (up.y + low.y);
    }
  }
}

}  // namespace feri
