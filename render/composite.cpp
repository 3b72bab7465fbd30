#include "render/composite.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <opencv2/imgproc.hpp>
#include <utility>

#include "render/bilinear.h"
#include "render/similarity.h"

namespace feri::render {
namespace {

// The union of triangles (at `pts`) as a mask over `box`, `scale` mask pixels to a pixel
// each way; false when the box is empty.
bool triangle_mask(const std::vector<int>& tris, const Mesh& mesh, const std::vector<cv::Point2f>& pts, cv::Size size,
                   cv::Rect& box, cv::Mat& mask, int scale = 1) {
  std::vector<cv::Point2f> corners;
  for (int t : tris)
    for (int v : mesh.triangles[size_t(t)].v) corners.push_back(pts[size_t(v)]);
  if (corners.empty()) return false;
  box = cv::boundingRect(corners) & cv::Rect(0, 0, size.width, size.height);
  if (box.area() == 0) return false;
  mask = cv::Mat::zeros(box.size() * scale, CV_8U);
  constexpr int kShift = 4;  // sub-pixel vertices
  for (int t : tris) {
    const auto& v = mesh.triangles[size_t(t)].v;
    const cv::Point2f e1 = pts[size_t(v[1])] - pts[size_t(v[0])], e2 = pts[size_t(v[2])] - pts[size_t(v[0])];
    // Collapsed (closed lips or lids) or turned over (lips or lids pressed past each other;
    // every template triangle has a positive cross product at rest): nothing to draw.
    if (e1.cross(e2) < 1.0f) continue;
    cv::Point p[3];
    for (int k = 0; k < 3; ++k) {
      // Pixel centres at integers: mask pixel (i, j) covers [i - 0.5, i + 0.5) / scale.
      cv::Point2f q = pts[size_t(mesh.triangles[size_t(t)].v[size_t(k)])] - cv::Point2f(float(box.x), float(box.y));
      q = (q + cv::Point2f(0.5f, 0.5f)) * float(scale) - cv::Point2f(0.5f, 0.5f);
      p[k] = cv::Point(int(std::lround(q.x * (1 << kShift))), int(std::lround(q.y * (1 << kShift))));
    }
    cv::fillConvexPoly(mask, p, 3, cv::Scalar(255), cv::LINE_8, kShift);
  }
  return cv::countNonZero(mask) > 0;
}

// A 3x3 Gaussian (sigma 0.8) of a small 8-bit mask, borders reflected as OpenCV's
// default. By hand because cv::GaussianBlur hands even a 60x30 mask to OpenCV's thread
// pool, whose workers then spin, which costs more CPU than the blur itself.
void soft_edge(const cv::Mat& mask, cv::Mat& alpha) {
  static const float k0 = [] {
    const cv::Mat k = cv::getGaussianKernel(3, 0.8, CV_32F);
    return k.at<float>(0);
  }();
  const float k1 = 1 - 2 * k0;
  const int w = mask.cols, h = mask.rows;
  auto reflect = [](int i, int n) { return n == 1 ? 0 : (i < 0 ? 1 : (i >= n ? n - 2 : i)); };
  cv::Mat rows(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    const uchar* m = mask.ptr<uchar>(y);
    float* r = rows.ptr<float>(y);
    for (int x = 0; x < w; ++x) r[x] = k0 * m[reflect(x - 1, w)] + k1 * m[x] + k0 * m[reflect(x + 1, w)];
  }
  alpha.create(h, w, CV_8U);
  for (int y = 0; y < h; ++y) {
    const float *a = rows.ptr<float>(reflect(y - 1, h)), *b = rows.ptr<float>(y), *c = rows.ptr<float>(reflect(y + 1, h));
    uchar* o = alpha.ptr<uchar>(y);
    for (int x = 0; x < w; ++x) o[x] = cv::saturate_cast<uchar>(k0 * a[x] + k1 * b[x] + k0 * c[x]);
  }
}

// The photo's light on the face, 1 for a well-lit face: the 90th percentile of the grey
// levels in `box` (between the eyes and the chin) against 200.
float light_level(const cv::Mat& photo, cv::Rect box) {
  box &= cv::Rect(0, 0, photo.cols, photo.rows);
  if (box.area() == 0) return 1;
  cv::Mat grey;
  cv::cvtColor(photo(box), grey, cv::COLOR_BGR2GRAY);
  std::vector<uchar> g(grey.begin<uchar>(), grey.end<uchar>());
  std::nth_element(g.begin(), g.begin() + long(g.size() * 9 / 10), g.end());
  return std::clamp(float(g[g.size() * 9 / 10]) / 200.f, 0.4f, 1.1f);
}

// The mean of each k x k block of an 8-bit mask: a supersampled mask's coverage per pixel.
cv::Mat coverage(const cv::Mat& fine, int k) {
  cv::Mat c(fine.rows / k, fine.cols / k, CV_8U);
  for (int y = 0; y < c.rows; ++y)
    for (int x = 0; x < c.cols; ++x) {
      int sum = 0;
      for (int j = 0; j < k; ++j) {
        const uchar* m = fine.ptr<uchar>(y * k + j) + x * k;
        for (int i = 0; i < k; ++i) sum += m[i];
      }
      c.at<uchar>(y, x) = uchar(sum / (k * k));
    }
  return c;
}

}  // namespace

// The first row and the height of a mask's union in each column (height 0: empty column).
Compositor::MouthColumns Compositor::columns_of(const cv::Mat& mask) {
  MouthColumns c;
  for (int x = 0; x < mask.cols; ++x) {
    int top = -1, bottom = -1;
    for (int y = 0; y < mask.rows; ++y)
      if (mask.at<uchar>(y, x)) {
        if (top < 0) top = y;
        bottom = y;
      }
    c.top.push_back(top);
    c.height.push_back(top < 0 ? 0.f : float(bottom - top + 1));
  }
  return c;
}

float Compositor::MouthColumns::at(float u) const {
  if (height.empty()) return 0;
  const float p = std::clamp(u * float(height.size()) - 0.5f, 0.f, float(height.size() - 1));
  const size_t i = size_t(p), j = std::min(i + 1, height.size() - 1);
  return height[i] + (height[j] - height[i]) * (p - float(i));
}

Compositor::Compositor(const FaceModel& face, const cv::Mat& photo, int threads)
    : photo_(photo), mesh_(face.mesh), warper_(threads) {
  for (const Triangle& t : mesh_.triangles) tris_.push_back(t.v);
  for (const MeshVertex& v : mesh_.vertices) rest_.push_back(v.p);
  const char* corners[2][2] = {{"3.11", "3.7"}, {"3.12", "3.8"}};
  const char* pupils[2] = {"3.5", "3.6"};
  const Region regions[2] = {Region::EyeLeft, Region::EyeRight};
  for (size_t i = 0; i < mesh_.triangles.size(); ++i) {
    if (mesh_.triangles[i].region == Region::MouthInterior) mouth_tris_.push_back(int(i));
    for (int e = 0; e < 2; ++e)
      if (mesh_.triangles[i].region == regions[e]) eyes_[e].triangles.push_back(int(i));
  }
  {
    std::vector<cv::Point2f> face_pts;
    for (const char* fp : {"3.7", "3.8", "3.11", "3.12", "2.1"})
      if (int v = mesh_.find_feature(fp); v >= 0) face_pts.push_back(rest_[size_t(v)]);
    if (face_pts.size() >= 2) light_ = light_level(photo_, cv::boundingRect(face_pts));
  }
  for (int e = 0; e < 2; ++e) {
    Eye& eye = eyes_[e];
    eye.corner_a = mesh_.find_feature(corners[e][0]);
    eye.corner_b = mesh_.find_feature(corners[e][1]);
    eye.yaw_fap = e == 0 ? 23 : 24;
    eye.pitch_fap = e == 0 ? 25 : 26;
    auto it = face.feature_points.find(pupils[e]);
    if (it != face.feature_points.end()) eye.pupil = it->second;
    if (eye.corner_a >= 0 && eye.corner_b >= 0)
      eye.eyeball_radius = float(cv::norm(rest_[size_t(eye.corner_a)] - rest_[size_t(eye.corner_b)]) * 0.5);
    // The iris: about 12 mm across in an eye opening about 29 mm wide, so 0.21 of the eye's
    // width in radius; at least half the lid opening (IRISD), which the lids often cover
    // part of. (Half the lid opening alone left a crescent of the photo's own iris beside
    // a turned one.)
    eye.iris_radius = std::max(float(face.fapu.irisd * 1024.0 * 0.5), 0.42f * eye.eyeball_radius);
    // The sclera's colour: the whitest eighth (by the least of the three channels: skin
    // and lashes are dark in blue) of the eye opening outside the iris. (The upper quartile
    // of each channel read the skin's colour in an eye behind glasses.)
    cv::Rect box;
    cv::Mat mask;
    std::vector<cv::Vec3b> px;
    if (triangle_mask(eye.triangles, mesh_, rest_, photo_.size(), box, mask))
      for (int y = 0; y < box.height; ++y)
        for (int x = 0; x < box.width; ++x) {
          cv::Point2f p(float(x + box.x), float(y + box.y));
          if (!mask.at<uchar>(y, x) || cv::norm(p - eye.pupil) < eye.iris_radius * 1.1) continue;
          px.push_back(photo_.at<cv::Vec3b>(y + box.y, x + box.x));
        }
    // A narrow or shadowed eye may show no sclera: then an off-white in the photo's light,
    // shaded by the lids.
    eye.sclera = cv::Vec3b(cv::Vec3f(198, 208, 224) * (0.7f * light_));
    if (!px.empty()) {
      auto whiteness = [](const cv::Vec3b& c) { return std::min({c[0], c[1], c[2]}); };
      const size_t n = std::max<size_t>(1, px.size() / 8);
      std::nth_element(px.begin(), px.begin() + long(n - 1), px.end(),
                       [&](const cv::Vec3b& a, const cv::Vec3b& b) { return whiteness(a) > whiteness(b); });
      cv::Vec3f sum(0, 0, 0);
      for (size_t i = 0; i < n; ++i) sum += cv::Vec3f(px[i]);
      const cv::Vec3f c = sum * (1.f / float(n));
      const float lo = std::min({c[0], c[1], c[2]}), hi = std::max({c[0], c[1], c[2]});
      if (hi - lo < 0.25f * hi && lo > 100.f * light_) eye.sclera = cv::Vec3b(c);  // white enough
    }
  }
  // The photo's own mouth opening per column (its parted lips show the photo, not a cavity).
  {
    cv::Rect box;
    cv::Mat mask;
    if (triangle_mask(mouth_tris_, mesh_, rest_, photo_.size(), box, mask)) rest_mouth_ = columns_of(mask);
  }
  int l = mesh_.find_feature("8.3"), r = mesh_.find_feature("8.4");
  if (l >= 0 && r >= 0) mouth_width_ = std::max(1.f, float(cv::norm(rest_[size_t(l)] - rest_[size_t(r)])));
  // Where the lips meet at rest: the inner corners and the midpoints of the inner lips'
  // upper and lower points (2.2/2.3 the middle, 2.6/2.8 and 2.7/2.9 the sides).
  MouthInterior& in = interior_;
  for (const char* c : {"2.4", "2.5"})
    if (int v = mesh_.find_feature(c); v >= 0) in.line.push_back(rest_[size_t(v)]);
  for (const auto& [up, low] : {std::pair{"2.2", "2.3"}, {"2.6", "2.8"}, {"2.7", "2.9"}}) {
    const int a = mesh_.find_feature(up), b = mesh_.find_feature(low);
    if (a >= 0 && b >= 0) in.line.push_back((rest_[size_t(a)] + rest_[size_t(b)]) * 0.5f);
  }
  std::sort(in.line.begin(), in.line.end(), [](cv::Point2f a, cv::Point2f b) { return a.x < b.x; });
  for (const Eye& e : eyes_)
    for (int v : {e.corner_a, e.corner_b})
      if (v >= 0) in.head.push_back(v);
  in.chin = mesh_.find_feature("2.1");
  in.centre = l >= 0 && r >= 0 ? (rest_[size_t(l)] + rest_[size_t(r)]) * 0.5f
                               : (in.line.empty() ? cv::Point2f() : (in.line.front() + in.line.back()) * 0.5f);
  // Teeth off-white under the photo's light (not the sclera's colour: many photos show
  // none, see below).
  in.enamel = cv::Vec3f(188, 208, 222) * light_;
}

float Compositor::MouthInterior::line_y(float x) const {
  if (line.empty()) return 0;
  if (x <= line.front().x) return line.front().y;
  for (size_t i = 1; i < line.size(); ++i)
    if (x <= line[i].x) {
      const float t = (x - line[i - 1].x) / std::max(1e-3f, line[i].x - line[i - 1].x);
      return line[i - 1].y + t * (line[i].y - line[i - 1].y);
    }
  return line.back().y;
}

void Compositor::add_source_layer(SourceLayer layer) {
  if (source_.empty()) source_ = photo_.clone();
  source_layers_.push_back(std::move(layer));
}

void Compositor::render(const std::vector<cv::Point2f>& deformed, const fap::Frame& f, cv::Mat& out) {
  for (const SourceLayer& layer : source_layers_) layer(photo_, source_, f);
  // Unmoved triangles keep the source's pixels, so a source layer shows there too.
  warper_.warp(source_layers_.empty() ? photo_ : source_, rest_, deformed, tris_, out);
  for (const Eye& e : eyes_) composite_eye(e, deformed, f, out);
  composite_mouth(deformed, out);
  for (const Layer& layer : layers_) layer(out, deformed, f);
}

void Compositor::composite_eye(const Eye& e, const std::vector<cv::Point2f>& deformed, const fap::Frame& f,
                               cv::Mat& out) const {
  if (e.triangles.empty() || e.corner_a < 0 || e.corner_b < 0) return;
  // The eye moves rigidly with its corners; the iris turns inside it.
  cv::Point2f t = ((deformed[size_t(e.corner_a)] - rest_[size_t(e.corner_a)]) +
                   (deformed[size_t(e.corner_b)] - rest_[size_t(e.corner_b)])) * 0.5f;
  const double yaw = f.value(e.yaw_fap) * fap::Fapu::au, pitch = f.value(e.pitch_fap) * fap::Fapu::au;
  // Eyeball yaw is positive to the face's left (the image's right), pitch positive down.
  cv::Point2f shift(float(e.eyeball_radius * std::sin(yaw)), float(e.eyeball_radius * std::sin(pitch)));
  const bool turned = shift.x != 0 || shift.y != 0;
  cv::Rect box;
  cv::Mat mask;
  if (!triangle_mask(e.triangles, mesh_, deformed, out.size(), box, mask)) return;
  const float r2 = e.iris_radius * e.iris_radius;
  // The lids shade the sclera: darker towards the opening's edge.
  cv::Mat to_lid;
  if (turned) cv::distanceTransform(mask, to_lid, cv::DIST_L2, 3);
  const float shade_span = std::max(1.f, e.iris_radius * 0.6f);
  for (int y = 0; y < box.height; ++y) {
    const uchar* m = mask.ptr<uchar>(y);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(y + box.y) + box.x;
    for (int x = 0; x < box.width; ++x) {
      if (!m[x]) continue;
      cv::Point2f q(float(x + box.x) - t.x, float(y + box.y) - t.y);  // in the photo
      if (!turned) {
        o[x] = cv::Vec3b(sample_bilinear<cv::Vec3b>(photo_, q.x, q.y));
        continue;
      }
      cv::Point2f dn = q - (e.pupil + shift), d0 = q - e.pupil;
      if (dn.dot(dn) < r2)
        o[x] = cv::Vec3b(sample_bilinear<cv::Vec3b>(photo_, q.x - shift.x, q.y - shift.y));  // the turned iris
      else if (d0.dot(d0) < r2)  // where the iris was
        o[x] = cv::Vec3b(cv::Vec3f(e.sclera) * (0.6f + 0.4f * std::min(1.f, to_lid.at<float>(y, x) / shade_span)));
      else
        o[x] = cv::Vec3b(sample_bilinear<cv::Vec3b>(photo_, q.x, q.y));
    }
  }
}

namespace {

// The mouth's inside, in the rest frame, in mouth widths W (the outer corners' distance at
// rest; about 50 mm on an adult). The upper teeth hang from the head, their edges kUpperShow
// below the line where the lips meet at rest (a relaxed mouth shows 1-3 mm of them when
// it parts); the lower teeth ride on the jaw, kJawToTeeth of the chin's motion (the
// incisors are nearer the jaw's hinge than the chin is), their edges just behind the upper
// ones when the jaw is closed. The upper edges curve up towards the corners (the smile
// line) and the lower ones down, so the teeth further round the arch show less.
constexpr float kUpperShow = 0.06f, kUpperLength = 0.22f, kLowerEdge = 0.01f, kLowerLength = 0.18f;
constexpr float kJawToTeeth = 0.85f, kSmileLine = 0.05f;
// The teeth's apparent edges from the middle outwards, |x| / W: the incisors, the canines
// and the premolars, narrower round the arch; beyond them the molars, in the dark.
constexpr float kToothEdges[] = {0, 0.115f, 0.205f, 0.275f, 0.33f, 0.375f, 0.415f, 0.45f, 0.485f};
constexpr int kNumTeeth = int(std::size(kToothEdges)) - 1;

struct Tooth {
  int id = 0;         // 1.. from the middle, negative on the image's left; 0: none
  float across = 0;   // 0..1 from the tooth's inner edge to its outer
  float gap = 0;      // distance to the nearest gap between teeth, in W
};
Tooth tooth_at(float x) {  // x from the mouth's middle, in W
  const float a = std::fabs(x);
  for (int i = 0; i < kNumTeeth; ++i)
    if (a < kToothEdges[i + 1]) {
      const float lo = kToothEdges[i], hi = kToothEdges[i + 1];
      return {x < 0 ? -(i + 1) : i + 1, (a - lo) / (hi - lo), std::min(a - lo, hi - a)};
    }
  return {};
}

float clamp01(float v) { return std::clamp(v, 0.f, 1.f); }

}  // namespace

void Compositor::composite_mouth(const std::vector<cv::Point2f>& deformed, cv::Mat& out) const {
  if (mouth_tris_.empty()) return;
  cv::Rect box;
  cv::Mat mask;
  if (!triangle_mask(mouth_tris_, mesh_, deformed, out.size(), box, mask)) return;
  const MouthColumns cols = columns_of(mask);
  // The alpha: the opening's coverage of each pixel (4 x 4 samples), softened a little.
  constexpr int kSamples = 4;
  cv::Rect fine_box;
  cv::Mat fine, alpha;
  triangle_mask(mouth_tris_, mesh_, deformed, out.size(), fine_box, fine, kSamples);
  soft_edge(coverage(fine, kSamples), alpha);
  const MouthInterior& in = interior_;
  const float W = mouth_width_;
  // The head's motion (the eye corners, rest to frame) and the jaw's within it.
  std::vector<cv::Point2f> rest_head, now_head;
  for (int v : in.head) rest_head.push_back(rest_[size_t(v)]), now_head.push_back(deformed[size_t(v)]);
  const Similarity to_rest = rest_head.size() >= 2 ? fit_similarity(now_head, rest_head) : Similarity{};
  const cv::Point2f jaw = in.chin >= 0 ? (to_rest(deformed[size_t(in.chin)]) - rest_[size_t(in.chin)]) * kJawToTeeth
                                       : cv::Point2f();
  for (int x = 0; x < box.width; ++x) {
    const int top = cols.top[size_t(x)], bottom = top + int(cols.height[size_t(x)]) - 1;
    const float h = cols.height[size_t(x)];
    if (h < 2) continue;  // lips barely apart: no cavity to show
    // Only the opening beyond the photo's own shows the inside, column by column (the
    // column at the same place between the mouth's ends at rest), so a photo with parted
    // lips renders unchanged at rest and a mouth opened at one side shows it there.
    const float opened = h - rest_mouth_.at((float(x) + 0.5f) / float(box.width));
    const float fade = std::min(1.f, (h - 1.f) / 3.f) * clamp01((opened - 1.f) / 4.f);
    if (fade <= 0) continue;
    // Less light reaches into a narrow opening.
    const float light = 0.6f + 0.4f * clamp01(h / (0.15f * W));
    for (int y = std::max(0, top - 1); y <= std::min(box.height - 1, bottom + 1); ++y) {
      const float a = alpha.at<uchar>(y, x) / 255.f * fade;
      if (a <= 0) continue;
      const cv::Point2f p = to_rest(cv::Point2f(float(x + box.x), float(y + box.y)));  // the head's frame
      const cv::Point2f q = p - jaw;                                                      // the jaw's frame
      // The lips' shadow: darker next to the upper and lower lips' edges.
      const float from_lips = float(std::min(y - top, bottom - y)) / (0.03f * W);
      const float shadow = 0.65f + 0.35f * clamp01(from_lips);
      const float su = (p.x - in.centre.x) / W, sl = (q.x - in.centre.x) / W;
      const float up_edge = in.line_y(p.x) + (kUpperShow - kSmileLine * 4 * su * su) * W;
      const float low_edge = in.line_y(q.x) + (kLowerEdge + kSmileLine * 2 * sl * sl) * W;
      cv::Vec3f c;
      auto enamel = [&](const Tooth& t, float along) {
        // Darker round the arch, in the gaps and away from the edge (towards the gum);
        // each tooth a shade of its own.
        const float around = 1.f - 0.6f * std::pow(clamp01(std::fabs(float(std::abs(t.id) - 1) / (kNumTeeth - 1))), 1.2f);
        const float gap = 0.55f + 0.45f * clamp01(t.gap * W / 0.9f);
        const float own = 1.f + 0.035f * float(((t.id * 7919) % 5 + 5) % 5 - 2) / 2.f;
        return in.enamel * (around * gap * own * (0.85f + 0.15f * clamp01(along)));
      };
      const Tooth tu = tooth_at(su), tl = tooth_at(sl);
      // Incisal edges rounded at each tooth's corners.
      const float round_u = tu.id ? 0.015f * W * std::pow(2 * tu.across - 1, 4.f) : 0.f;
      const float round_l = tl.id ? 0.012f * W * std::pow(2 * tl.across - 1, 4.f) : 0.f;
      if (tu.id && p.y <= up_edge - round_u && p.y >= up_edge - kUpperLength * W) {
        c = enamel(tu, (p.y - (up_edge - kUpperLength * W)) / (kUpperLength * W));
      } else if (tu.id && p.y < up_edge - kUpperLength * W) {
        c = cv::Vec3f(95, 100, 175);  // the upper gum
      } else if (tl.id && q.y >= low_edge + round_l && q.y <= low_edge + kLowerLength * W) {
        c = enamel(tl, 1.f - (q.y - low_edge) / (kLowerLength * W));
      } else if (tl.id && q.y > low_edge + kLowerLength * W) {
        c = cv::Vec3f(95, 100, 175);  // the lower gum
      } else if (q.y >= low_edge - (0.025f - 0.12f * sl * sl) * W) {
        // The tongue behind the lower teeth: its front lit, its back in the dark.
        const float depth = clamp01((q.y - low_edge) / (0.08f * W) + 0.5f);
        c = cv::Vec3f(70, 72, 150) * (0.45f + 0.4f * depth) * (1.f - 0.5f * clamp01(std::fabs(sl) * 2));
      } else {
        // The cavity: darkest at the back, in the middle of the opening.
        const float mid = 1.f - std::fabs((float(y - top) - h * 0.5f) / std::max(1.f, h * 0.5f));
        c = cv::Vec3f(34, 28, 64) * (1.f - 0.5f * mid) * (1.f - 0.4f * clamp01(std::fabs(su) * 2));
      }
      c *= light * shadow;
      cv::Vec3b& o = out.at<cv::Vec3b>(y + box.y, x + box.x);
      for (int k = 0; k < 3; ++k) o[k] = cv::saturate_cast<uchar>(o[k] * (1 - a) + c[k] * a);
    }
  }
}

}  // namespace feri::render
