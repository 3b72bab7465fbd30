// The inner lip edges from colour (feri/track/inner_lips.h).
//
// dlib's shape predictor places the inner lip points poorly on the renderer's open mouth: it
// follows the teeth bands and the jaw rather than the lips, and the flow breaks over the
// cavity. The lips
// themselves are easy to see there: between the outer lip points (which dlib and the flow
// track well), each column of an open mouth runs lip, then teeth or cavity, then lip again.
// Each lip's colour is sampled near its outer contour in the same frame, so it follows the
// lighting and the person; the inner edges are where the colour leaves both. On a real
// mouth the colour is less sure (the teeth can be near the lower lip's colour, and the dark
// line between closed lips is not lip either), so dlib's points move into the mouth only
// over clear lip, and a closed mouth's contact line is left alone.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "fap/fap.h"

#include "feri/track/inner_lips.h"
#include "feri/track/landmark_geometry.h"
#include "feri/track/landmark_map.h"
#include "render/face_model.h"

namespace feri {
namespace {

// The columns: {outer upper, inner upper, inner lower, outer lower} landmarks (iBUG).
constexpr int kColumns[3][4] = {{50, 61, 67, 58}, {51, 62, 66, 57}, {52, 63, 65, 56}};
constexpr float kStep = 0.25f;     // profile sampling, pixels
constexpr float kThreshold = 3.f;  // colour distance (lip standard deviations) that is not lip
constexpr float kMinSigma = 4.f;   // YCrCb levels: the floor of the lip colour's spread
constexpr double kMinOpening = 0.05;  // inter-ocular distances: thinner is the line where the lips meet
// move_towards_lip_bodies: the weight of the picture's inner lip point against its lip's body,
// and how far apart (inter-ocular distances) the two tell that the body has lost the lip.
constexpr float kLipBodyPicture = 0.35f;
constexpr double kLipBodyLost = 0.05;

// How open a column of the mouth is, 0 to 1, from the gap between its inner lip edges:
// closed below kMinOpening inter-ocular distances (the line where the lips meet), fully
// open from twice that, so that a mouth at the threshold does not jitter.
float openness(float gap, double iod) {
  const float min_opening = std::max(1.f, float(kMinOpening * iod));  // pixels
  return std::clamp((gap - min_opening) / min_opening, 0.f, 1.f);
}

// Bilinear sample of a CV_32FC3 image, the mean of the columns x-1, x, x+1 (the lip line's
// texture and the codec's noise averaged a little across). Weighted sums, not
// render::sample_bilinear's lerp: the two differ in the last float bit, and the tracker's
// results on real motion follow that bit.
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

LipColour lip_colour(const cv::Mat& ycc, std::span<const cv::Point2f> lm, bool lower) {
  if (lm.size() != size_t(render::kNumLandmarks)) throw std::invalid_argument("lip_colour: expected 68 landmarks");
  // Samples 20-40% of the way from each outer lip point in kColumns to its inner one, on
  // those columns and halfway between them: the inner guesses may be off by a few pixels,
  // so the samples stay near the outer points, and the median and its absolute deviation
  // ignore the few that miss. Each lip has its own: lit from above, an upper lip is darker
  // than the lower one, whose colour can be near the teeth's.
  std::vector<float> ch[3];
  auto add = [&](cv::Point2f outer, cv::Point2f inner) {
    for (float f = 0.2f; f <= 0.4f + 1e-3f; f += 0.1f) {
      const cv::Point2f p = outer + (inner - outer) * f;
      const cv::Vec3f c = sample(ycc, p.x, p.y);
      for (int k = 0; k < 3; ++k) ch[k].push_back(c[k]);
    }
  };
  const int o = lower ? 3 : 0, n = lower ? 2 : 1;
  for (int i = 0; i < 3; ++i) {
    add(lm[size_t(kColumns[i][o])], lm[size_t(kColumns[i][n])]);
    if (i < 2)
      add((lm[size_t(kColumns[i][o])] + lm[size_t(kColumns[i + 1][o])]) * 0.5f,
          (lm[size_t(kColumns[i][n])] + lm[size_t(kColumns[i + 1][n])]) * 0.5f);
  }
  LipColour lc;
  for (int k = 0; k < 3; ++k) {
    std::vector<float>& v = ch[k];
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    lc.mean[k] = v[v.size() / 2];
    for (float& x : v) x = std::fabs(x - lc.mean[k]);
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    lc.sigma[k] = std::max(1.4826f * v[v.size() / 2], kMinSigma);
  }
  return lc;
}

float LipColour::distance(const cv::Vec3f& c) const {
  float s = 0;
  for (int k = 0; k < 3; ++k) s += (c[k] - mean[k]) * (c[k] - mean[k]) / (sigma[k] * sigma[k]);
  return std::sqrt(s / 3);
}

InnerLipEdges inner_lip_edges(const cv::Mat& ycc, const LipColour& upper, const LipColour& lower, float x, float outer_up,
                              float inner_up, float inner_low, float outer_low) {
  InnerLipEdges e;
  if (!(outer_low - outer_up > 4 * kStep)) return e;
  // Along the column, from 30% of the way into the upper lip (where its colour was sampled)
  // to 30% into the lower one: how far each sample is from the nearer lip's colour.
  const float y0 = outer_up + 0.3f * (inner_up - outer_up), y1 = outer_low + 0.3f * (inner_low - outer_low);
  std::vector<float> d;
  for (float y = y0; y <= y1; y += kStep) {
    const cv::Vec3f c = sample(ycc, x, y);
    d.push_back(std::min(upper.distance(c), lower.distance(c)));
  }
  const int n = int(d.size());
  int a = 0, b = n - 1;
  while (a < n && d[size_t(a)] <= kThreshold) ++a;
  while (b >= 0 && d[size_t(b)] <= kThreshold) --b;
  // Lip all the way (closed), or not lip where the lip was sampled (the landmarks are off).
  if (a >= n || a == 0 || b == n - 1) return e;
  // Sub-sample crossing of the threshold between sample i (lip) and j (not lip).
  auto crossing = [&](int i, int j) {
    const float di = d[size_t(i)], dj = d[size_t(j)];
    return float(i) + float(j - i) * (kThreshold - di) / std::max(1e-6f, dj - di);
  };
  e.open = true;
  e.upper = y0 + kStep * crossing(a - 1, a);
  e.lower = y0 + kStep * crossing(b + 1, b);
  // How like a lip the column is from each guess to a pixel short of the edge found inside
  // it (the last pixel is the edge's own blur).
  auto worst = [&](float from, float to) {
    float m = 0;
    for (int i = std::max(0, int((from - y0) / kStep)); i < n && y0 + float(i) * kStep < to - 1.f; ++i) m = std::max(m, d[size_t(i)]);
    return m;
  };
  e.upper_doubt = e.upper > inner_up ? worst(inner_up, e.upper) : 0.f;
  e.lower_doubt = e.lower < inner_low ? worst(e.lower + 1.f, inner_low + 1.f) : 0.f;
  return e;
}

namespace {

// The mouth's box in YCrCb (CV_32FC3), `below` pixels more under it and `above` over it,
// with a margin for the 3-pixel columns and the bilinear samples; the landmarks in its
// pixels. False where the box is too small to read.
struct MouthPatch {
  cv::Mat ycc;
  cv::Point2f origin;
  std::vector<cv::Point2f> local;
};
bool mouth_patch(const cv::Mat& bgr, std::span<const cv::Point2f> lm, int below, int above, MouthPatch& m) {
  if (lm.size() != size_t(render::kNumLandmarks) || bgr.empty()) return false;
  std::vector<cv::Point2f> mouth(lm.begin() + 48, lm.begin() + 68);
  cv::Rect box = cv::boundingRect(mouth);
  box.x -= 3, box.y -= 3 + above, box.width += 6, box.height += 6 + below + above;
  box &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (box.width < 8 || box.height < 4) return false;
  cv::cvtColor(bgr(box), m.ycc, cv::COLOR_BGR2YCrCb);
  m.ycc.convertTo(m.ycc, CV_32F);
  m.origin = cv::Point2f(float(box.x), float(box.y));
  m.local.resize(lm.size());
  for (size_t i = 0; i < lm.size(); ++i) m.local[i] = lm[i] - m.origin;
  return true;
}

}  // namespace

void refine_inner_lips(const cv::Mat& bgr, std::vector<cv::Point2f>& lm) {
  MouthPatch m;
  if (!mouth_patch(bgr, lm, 0, 0, m)) return;
  const cv::Mat& ycc = m.ycc;
  const cv::Point2f o = m.origin;
  const LipColour upper = lip_colour(ycc, m.local, false), lower = lip_colour(ycc, m.local, true);
  const double iod = inter_ocular(lm);
  for (const auto& c : kColumns) {
    cv::Point2f& up = lm[size_t(c[1])];
    cv::Point2f& low = lm[size_t(c[2])];
    const float x = 0.5f * (up.x + low.x) - o.x;
    const InnerLipEdges e = inner_lip_edges(ycc, upper, lower, x, lm[size_t(c[0])].y - o.y, up.y - o.y, low.y - o.y,
                                            lm[size_t(c[3])].y - o.y);
    // Into the mouth only over clear lip. Where dlib errs on the renderer's mouth, it puts
    // an inner point on the teeth bands or short of them in the lip; but the colour may
    // take a real mouth's teeth for lip (where they are near the lower lip's colour, the
    // colour's edges lie inside dlib's, which are right).
    // The dark line between closed lips is no opening either (read as one, it would lift a
    // closed upper inner lip by its width, and a closed mouth would read as a faint smile):
    // the points move as far as the column is open (openness).
    if (e.open) {
      const float w = openness(e.lower - e.upper, iod);
      if (e.upper + o.y < up.y || e.upper_doubt < kThreshold / 2) up.y += (e.upper + o.y - up.y) * w;
      if (e.lower + o.y > low.y || e.lower_doubt < kThreshold / 2) low.y += (e.lower + o.y - low.y) * w;
    }
  }
}

namespace {

// The lip-to-skin edge on the column x (the patch's pixels), scanning from `from` (the
// image's height on the lip's side) to `to` (the skin's): the colour furthest from the lip's
// in the scan's half on the skin's side is the skin's (or the shadow beside the lip),
// averaged over a pixel; the edge is where the colour passes halfway from the lip's to that,
// the first place back from there (the scan may reach past the lip into the mouth). NaN
// unless that colour lies `clear` spreads from the lip's.
float lip_edge(const MouthPatch& m, const LipColour& lip, float x, float from, float to, float clear) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (!(std::fabs(to - from) > 16 * kStep)) return nan;
  const float step = to > from ? kStep : -kStep, y0 = from - m.origin.y;
  std::vector<cv::Vec3f> c;
  std::vector<float> d;
  for (int i = 0; float(i) * kStep <= std::fabs(to - from); ++i) {
    c.push_back(sample(m.ycc, x, y0 + float(i) * step));
    d.push_back(lip.distance(c.back()));
  }
  const int n = int(c.size()), px = int(1 / kStep);
  const int peak = int(std::max_element(d.begin() + n / 2, d.end()) - d.begin());
  cv::Vec3f skin(0, 0, 0);
  int count = 0;
  for (int i = std::max(0, peak - px / 2); i <= std::min(n - 1, peak + px / 2); ++i) skin += c[size_t(i)], ++count;
  skin /= float(count);
  if (lip.distance(skin) < clear) return nan;
  // Each sample's place from the lip's colour (0) to the skin's (1); back from the skin, the
  // first sample under halfway that stays under it for a pixel.
  const cv::Vec3f axis = skin - lip.mean;
  const float a2 = axis.dot(axis);
  auto place = [&](int i) { return (c[size_t(i)] - lip.mean).dot(axis) / a2; };
  for (int a = std::min(peak, n - 2); a >= px; --a) {
    bool under = true;
    for (int k = a; k > a - px && under; --k) under = place(k) <= 0.5f;
    if (!under) continue;
    const float ta = place(a), tb = place(a + 1);
    return m.origin.y + y0 + step * (float(a) + (0.5f - ta) / std::max(1e-6f, tb - ta));
  }
  return nan;
}

}  // namespace

std::array<float, 3> outer_lip_edges(const cv::Mat& bgr, std::span<const cv::Point2f> lm, bool upper,
                                     const std::array<float, 3>& from, const std::array<float, 3>& to, float clear) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::array<float, 3> e{nan, nan, nan};
  if (lm.size() != size_t(render::kNumLandmarks)) return e;
  // The mouth's box reaches the outer lip points; the scans go that much further.
  const size_t first = upper ? 50 : 56, middle = first + 1;
  const float beyond = upper ? lm[middle].y - std::min({to[0], to[1], to[2]}) : std::max({to[0], to[1], to[2]}) - lm[middle].y;
  const int margin = int(std::ceil(std::max(0.f, beyond))) + 2;
  MouthPatch m;
  if (!mouth_patch(bgr, lm, upper ? 0 : margin, upper ? margin : 0, m)) return e;
  const LipColour lip = lip_colour(m.ycc, m.local, !upper);
  for (size_t k = 0; k < 3; ++k) e[k] = lip_edge(m, lip, m.local[first + k].x, from[k], to[k], clear);
  return e;
}

namespace {

// One column of the mouth as landmarks: an inner lip point of each lip and their outer
// counterparts.
struct LipColumn {
  size_t inner_upper, inner_lower, outer_upper, outer_lower;
};

// From the FAP table: each FAP that lowers a point of the upper inner lip ("lower_t_" + a
// place) faces the one that raises the lower lip there ("raise_b_" + the place), and each
// has an outer lip counterpart, the same name with "_o"; their feature points as landmarks.
const std::vector<LipColumn>& lip_columns() {
  static const std::vector<LipColumn> columns = [] {
    auto landmark = [](const std::string& fap) {
      const int k = fap::find_fap(fap);
      if (k == 0) throw std::logic_error("FAP table: no " + fap);
      for (const LandmarkFeaturePoint& p : landmark_feature_points())
        if (p.id == fap::fap_info(k).feature_point && p.landmarks.size() == 1) return size_t(p.landmarks[0]);
      throw std::logic_error(fap + "'s feature point is not one landmark");
    };
    std::vector<LipColumn> v;
    for (const fap::FapInfo& f : fap::fap_table()) {
      const std::string name = f.name;
      if (!name.starts_with("lower_t_") || name.ends_with("_o")) continue;
      const std::string lower = "raise_b_" + name.substr(8);
      v.push_back({landmark(name), landmark(lower), landmark(name + "_o"), landmark(lower + "_o")});
    }
    return v;
  }();
  return columns;
}

}  // namespace

void move_towards_lip_bodies(std::vector<cv::Point2f>& lm, std::span<const cv::Point2f> neutral) {
  if (lm.size() != size_t(render::kNumLandmarks) || neutral.size() != lm.size()) return;
  const float iod = float(inter_ocular(lm));
  const float lost = float(kLipBodyLost * iod);
  // The picture's point weighed against the body's; with_lost, moving over to the picture's
  // alone as the two lie from kLipBodyLost to 1.5 times that apart.
  auto weigh = [&](float seen, float body, bool with_lost) {
    const float d = seen - body;
    const float w = with_lost ? std::clamp((std::fabs(d) - lost) / (0.5f * lost), 0.f, 1.f) : 0.f;
    return body + (kLipBodyPicture + (1 - kLipBodyPicture) * w) * d;
  };
  for (const LipColumn& c : lip_columns()) {
    cv::Point2f &up = lm[c.inner_upper], &low = lm[c.inner_lower];
    // Where each inner point would be had it moved as its outer counterpart did.
    const float body_up = neutral[c.inner_upper].y + lm[c.outer_upper].y - neutral[c.outer_upper].y;
    const float body_low = neutral[c.inner_lower].y + lm[c.outer_lower].y - neutral[c.outer_lower].y;
    // Closed, the picture's point is the contact line: each inner point on its side of it,
    // or past it towards its body. Open, far from its body, the outer point's flow has
    // lost the lip (the outer lower lip on xface's streams) more often than the inner edge.
    const float closed_up = std::max(up.y, weigh(up.y, body_up, false));
    const float closed_low = std::min(low.y, weigh(low.y, body_low, false));
    const float open_up = weigh(up.y, body_up, true), open_low = weigh(low.y, body_low, true);
    const float open = openness(low.y - up.y, iod);
    up.y = open * open_up + (1 - open) * closed_up;
    low.y = open * open_low + (1 - open) * closed_low;
  }
}

}  // namespace feri
