#include "feri/track.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <future>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <thread>

#include "render/face_model.h"
#include "render/mesh_template.h"
#include "render/video.h"

namespace feri {
namespace {

// ---------------------------------------------------------------------------------------
// The landmark map, generated from spec/landmark-feature-points.tsv.

struct Row {
  const char* id;
  const char* landmarks;
  const char* description;
};
const Row kRows[] = {
#include "landmark_feature_points.inc"
};

std::vector<LandmarkFeaturePoint> parse_map() {
  std::vector<LandmarkFeaturePoint> out;
  for (const Row& r : kRows) {
    LandmarkFeaturePoint p{r.id, {}, r.description};
    std::string s = r.landmarks;
    size_t start = 0;
    while (start <= s.size()) {
      size_t end = s.find(',', start);
      if (end == std::string::npos) end = s.size();
      int v = std::stoi(s.substr(start, end - start));
      if (v < 0 || v >= render::kNumLandmarks) throw std::logic_error("landmark-feature-points.tsv: bad index " + s);
      p.landmarks.push_back(v);
      start = end + 1;
    }
    out.push_back(std::move(p));
  }
  return out;
}

cv::Point2f mean_of(std::span<const cv::Point2f> lm, int first, int last) {
  cv::Point2f s(0, 0);
  for (int i = first; i <= last; ++i) s += lm[i];
  return s * (1.0f / float(last - first + 1));
}

cv::Point2f eye_right(std::span<const cv::Point2f> lm) { return mean_of(lm, 36, 41); }  // image left
cv::Point2f eye_left(std::span<const cv::Point2f> lm) { return mean_of(lm, 42, 47); }   // image right

double norm(cv::Point2f p) { return std::hypot(double(p.x), double(p.y)); }

// ---------------------------------------------------------------------------------------
// Curves

using render::kCurves;
using render::kNumCurves;

// Closed uniform Catmull-Rom spline through `ctrl`, resampled to n points evenly spaced by
// arc length, the first at ctrl[0].
std::vector<cv::Point2f> resample_closed(const std::vector<cv::Point2f>& ctrl, int n) {
  const int m = int(ctrl.size());
  constexpr int kSub = 8;
  std::vector<cv::Point2f> poly;
  poly.reserve(size_t(m * kSub + 1));
  for (int i = 0; i < m; ++i) {
    const cv::Point2f p0 = ctrl[(i + m - 1) % m], p1 = ctrl[i], p2 = ctrl[(i + 1) % m], p3 = ctrl[(i + 2) % m];
    for (int k = 0; k < kSub; ++k) {
      const float t = float(k) / kSub, t2 = t * t, t3 = t2 * t;
      poly.push_back(0.5f * ((2 * p1) + (p2 - p0) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t2 + (3 * p1 - p0 - 3 * p2 + p3) * t3));
    }
  }
  poly.push_back(ctrl[0]);
  std::vector<double> cum(poly.size(), 0.0);
  for (size_t i = 1; i < poly.size(); ++i) cum[i] = cum[i - 1] + norm(poly[i] - poly[i - 1]);
  const double total = cum.back();
  std::vector<cv::Point2f> out;
  out.reserve(size_t(n));
  size_t j = 0;
  for (int k = 0; k < n; ++k) {
    const double s = total * k / n;
    while (j + 2 < poly.size() && cum[j + 1] < s) ++j;
    const double seg = cum[j + 1] - cum[j];
    const float t = seg > 0 ? float((s - cum[j]) / seg) : 0.f;
    out.push_back(poly[j] + (poly[j + 1] - poly[j]) * t);
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Head pose: a generic 3D face of our own numbers (millimetres; x to the image's right,
// y down, z away from the camera), for the rigid landmarks only.

struct ModelPoint {
  int landmark;
  float x, y, z;
};
constexpr ModelPoint kFace3d[] = {
    {36, -44, 0, 12}, {39, -15, 1, 4},  {42, 15, 1, 4},   {45, 44, 0, 12},  {27, 0, -3, -2},
    {28, 0, 10, -9},  {29, 0, 22, -16}, {30, 0, 34, -24}, {31, -13, 42, -6}, {32, -7, 44, -11},
    {33, 0, 45, -14}, {34, 7, 44, -11}, {35, 13, 42, -6},
};
// 27, the top of the nose bridge, moves with the brows (the renderer moves it 3 px with a
// 9 px brow raise, as the skin there does), so the pose takes part of a brow raise away
// (closed loop brow slope 0.82; 0.87-0.89 without 27 in NeutralPose). It stays: without
// it the eyelids' r fell from 0.94-0.96 to 0.88 (other motion leaking into the lid points).
constexpr int kRigid[] = {36, 39, 42, 45, 27, 28, 29, 30, 31, 32, 33, 34, 35};
// The pose relative to the neutral frame (NeutralPose, whose stabilisation every FAP is
// measured after) rests on the points no FAP moves: the eye corners, the nose bridge and
// the columella base. Not the nose tip and nostrils (FAPs 61-64 move them, and a flared
// nostril or a bent tip turned the head: on the renderer's own landmarks bend_nose slope
// 0.57, open_jaw 1.15, shift_jaw r 0.82), nor the nostrils' inner points 32/34 (they move
// with the flare: second closed loop lower_t_midlip_o r 0.95 -> 0.97), nor 29, low on the
// bridge, which the renderer moves by half the tip's raise or bend (FAPs 63/64): with it
// the still head of the second closed loop read pitch and yaw RMS 1500 / 2100 units, r
// -0.94 with 63 / 64, and the lower lids and shift_jaw r 0.79 / 0.83 / 0.93 instead of
// 0.86 / 0.92 / 0.97 (franck open_jaw vs lip gap 0.921 with it, 0.929 without).
constexpr int kPoseRigid[] = {36, 39, 42, 45, 27, 28, 33};

HeadPose pose_from(std::span<const cv::Point2f> lm, cv::Size image, cv::Mat* rvec, cv::Mat* tvec, bool guess) {
  HeadPose p;
  const cv::Point2f d = eye_left(lm) - eye_right(lm);
  p.roll = -std::atan2(double(d.y), double(d.x));
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  for (const ModelPoint& m : kFace3d) {
    obj.emplace_back(m.x, m.y, m.z);
    img.push_back(lm[m.landmark]);
  }
  const double f = image.width;
  const cv::Matx33d K(f, 0, image.width / 2.0, 0, f, image.height / 2.0, 0, 0, 1);
  // SQPnP finds the global minimum of the reprojection error from scratch every frame (an
  // iterative solver chained from the previous pose can run away into a flipped pose).
  cv::Mat r, t;
  (void)guess;
  if (!cv::solvePnP(obj, img, K, cv::noArray(), r, t, false, cv::SOLVEPNP_SQPNP)) return p;
  cv::Matx33d R;
  cv::Rodrigues(r, R);
  // The face's forward direction (towards the camera: -z in the model) in camera coordinates.
  const cv::Vec3d fwd(-R(0, 2), -R(1, 2), -R(2, 2));
  p.yaw = std::atan2(fwd[0], -fwd[2]);                    // nose towards the image's right = face's left
  p.pitch = std::asin(std::clamp(fwd[1], -1.0, 1.0));     // nose down
  if (rvec) *rvec = r, *tvec = t;
  return p;
}

}  // namespace

// ---------------------------------------------------------------------------------------

const std::vector<LandmarkFeaturePoint>& landmark_feature_points() {
  static const std::vector<LandmarkFeaturePoint> m = parse_map();
  return m;
}

fap::FeaturePoints feature_points_from_landmarks(std::span<const cv::Point2f> lm) {
  if (lm.size() != size_t(render::kNumLandmarks)) throw std::invalid_argument("expected 68 landmarks");
  fap::FeaturePoints fp;
  for (const LandmarkFeaturePoint& p : landmark_feature_points()) {
    cv::Point2f s(0, 0);
    for (int i : p.landmarks) s += lm[i];
    s *= 1.0f / float(p.landmarks.size());
    fp[p.id] = render::image_to_face(s);
  }
  return fp;
}

render::CurvePoints edge_curves(std::span<const cv::Point2f> lm) {
  const cv::Point2f er = eye_right(lm), el = eye_left(lm);
  const float iod = float(std::max(1e-3, norm(el - er)));
  const cv::Point2f e = (el - er) * (1.0f / iod);  // along the eye line, towards the image's right
  const cv::Point2f u(e.y, -e.x);                  // up the face (image y decreases)
  render::CurvePoints out;
  std::vector<cv::Point2f> c;

  // outline: jaw 0..16, then an elliptic arc over the forehead back to 0.
  for (int i = 0; i <= 16; ++i) c.push_back(lm[i]);
  {
    const cv::Point2f centre = (lm[0] + lm[16]) * 0.5f;
    const float a = float(norm(lm[16] - lm[0])) * 0.5f;
    float brow = 0;
    for (int i = 17; i <= 26; ++i) brow = std::max(brow, (lm[i] - centre).dot(u));
    const float h = brow + 0.7f * iod;
    const cv::Point2f ax = (lm[16] - lm[0]) * (0.5f / std::max(a, 1e-3f));
    for (int k = 1; k <= 7; ++k) {
      const float th = float(std::numbers::pi) * float(k) / 8.f;
      c.push_back(centre + ax * (a * std::cos(th)) + u * (h * std::sin(th)));
    }
  }
  out[0] = resample_closed(c, kCurves[0].samples);

  // brows: the landmark line offset up, then back offset down (a closed band).
  const float t = 0.06f * iod;
  auto brow = [&](int first) {
    std::vector<cv::Point2f> b;
    for (int i = first; i < first + 5; ++i) b.push_back(lm[i] + u * t);
    for (int i = first + 4; i >= first; --i) b.push_back(lm[i] - u * t);
    return b;
  };
  out[1] = resample_closed(brow(22), kCurves[1].samples);  // face's left brow: landmarks 22..26
  out[2] = resample_closed(brow(17), kCurves[2].samples);

  auto range = [&](int first, int last) {
    std::vector<cv::Point2f> r;
    for (int i = first; i <= last; ++i) r.push_back(lm[i]);
    return r;
  };
  out[3] = resample_closed(range(42, 47), kCurves[3].samples);
  out[4] = resample_closed(range(36, 41), kCurves[4].samples);

  // nose: bridge top, down the image-right side round the nostrils, up the other side.
  {
    const cv::Point2f sl = lm[35] - lm[33], sr = lm[31] - lm[33];
    std::vector<cv::Point2f> n = {lm[27], lm[29] + sl * 0.6f, lm[35] + sl * 0.3f, lm[35], lm[34],
                                  lm[33], lm[32],              lm[31], lm[31] + sr * 0.3f, lm[29] + sr * 0.6f};
    out[5] = resample_closed(n, kCurves[5].samples);
  }
  out[6] = resample_closed(range(48, 59), kCurves[6].samples);
  return out;
}

std::span<const int> rigid_landmarks() { return kRigid; }

double inter_ocular(std::span<const cv::Point2f> lm) { return norm(eye_left(lm) - eye_right(lm)); }

HeadPose estimate_pose(std::span<const cv::Point2f> lm, cv::Size image) {
  return pose_from(lm, image, nullptr, nullptr, false);
}

std::vector<cv::Point2f> stabilise(std::span<const cv::Point2f> frame, std::span<const cv::Point2f> neutral) {
  const Similarity s = fit_similarity(frame, neutral, kRigid);
  std::vector<cv::Point2f> out;
  out.reserve(frame.size());
  for (cv::Point2f p : frame) out.push_back(s(p));
  return out;
}

// ---------------------------------------------------------------------------------------
// Pose relative to the neutral frame (the renderer's weak-perspective model)

NeutralPose::NeutralPose(std::span<const cv::Point2f> neutral) : neutral_(neutral.begin(), neutral.end()) {
  if (neutral.size() != size_t(render::kNumLandmarks)) throw std::invalid_argument("expected 68 landmarks");
  const render::MeshTemplate& t = render::mesh_template();
  // The template's depths scaled as the renderer's fit scales them (render/fit.cpp): by the
  // similarity from the template's landmark vertices to the landmarks, not by the eye
  // centres' distance (5% larger on the default face, which read yaw 5% low).
  std::vector<cv::Point2f> from, to;
  for (const render::TemplateVertex& v : t.vertices)
    if (v.landmark >= 0 && v.landmark < render::kNumLandmarks)
      from.emplace_back(float(v.p.x), float(v.p.y)), to.push_back(neutral[size_t(v.landmark)]);
  const double scale = from.size() >= 2 ? fit_similarity(from, to).scale() : inter_ocular(neutral);
  depth_.assign(neutral.size(), 0.f);
  for (const render::TemplateVertex& v : t.vertices)
    if (v.landmark >= 0 && v.landmark < render::kNumLandmarks) depth_[size_t(v.landmark)] = float(v.depth * scale);
  for (int i : kPoseRigid) centre_ += cv::Point2d(neutral[size_t(i)]);
  centre_ *= 1.0 / double(std::size(kPoseRigid));
}

cv::Point2f NeutralPose::apply(const RelativePose& p, size_t i, cv::Point2f q) const {
  const double x = q.x - centre_.x, y = q.y - centre_.y, d = depth_[i];
  const double u = x * std::cos(p.yaw) + d * std::sin(p.yaw), v = y * std::cos(p.pitch) + d * std::sin(p.pitch);
  const double cr = std::cos(p.roll), sr = std::sin(p.roll);
  return {float(p.scale * (u * cr + v * sr) + p.t.x), float(p.scale * (-u * sr + v * cr) + p.t.y)};
}

// The outer eye corners' height counts for 0.3 in the pose fit: it follows the lids and the
// skin above the corner (which a brow raise lifts) in the flow, while their x and the other
// rigid points hold. On a still head the outer brows alone read pitch / yaw RMS 940 / 1160
// units with full weight, 360 / 1040 with 0.3; second closed loop lower lids r 0.86 / 0.92
// -> 0.92 / 0.94 and shift_jaw 0.97 -> 0.99, first loop roll RMS 299 -> 288, franck
// open_jaw vs lip gap 0.929 -> 0.935 (0.5 and 0.15 read within 0.02 of these; 0 lost 0.05
// on the right lower lid).
constexpr double kOuterCornerHeightWeight = 0.3;

RelativePose NeutralPose::fit(std::span<const cv::Point2f> frame, bool with_pitch) const {
  if (frame.size() != neutral_.size()) throw std::invalid_argument("expected 68 landmarks");
  // Start from the similarity of the rigid landmarks (angle() is clockwise on screen).
  const Similarity sim = fit_similarity(neutral_, frame, kPoseRigid);
  RelativePose p;
  p.scale = sim.scale();
  p.roll = -sim.angle();
  p.t = cv::Point2d(sim(cv::Point2f(centre_)));
  const double huber = 0.03 * std::max(1e-6, inter_ocular(neutral_)) * p.scale;
  for (int iter = 0; iter < 20; ++iter) {
    cv::Matx66d JtJ = cv::Matx66d::zeros();
    cv::Vec6d Jtr = cv::Vec6d::all(0);
    const double ca = std::cos(p.yaw), sa = std::sin(p.yaw), cb = std::cos(p.pitch), sb = std::sin(p.pitch);
    const double cr = std::cos(p.roll), sr = std::sin(p.roll), sc = p.scale;
    for (int i : kPoseRigid) {
      const double x = neutral_[size_t(i)].x - centre_.x, y = neutral_[size_t(i)].y - centre_.y, d = depth_[size_t(i)];
      const double u = x * ca + d * sa, v = y * cb + d * sb;
      const double px = sc * (u * cr + v * sr) + p.t.x, py = sc * (-u * sr + v * cr) + p.t.y;
      const double rx = frame[size_t(i)].x - px, ry = frame[size_t(i)].y - py;
      const double e = std::hypot(rx, ry), w = e > huber ? huber / e : 1.0;
      const double du = -x * sa + d * ca, dv = -y * sb + d * cb;
      // d(px, py) / d(scale, roll, yaw, pitch, tx, ty)
      const double pw = with_pitch ? 1.0 : 0.0;  // held at 0: the SVD solve then leaves it there
      const cv::Vec6d jx(u * cr + v * sr, sc * (-u * sr + v * cr), sc * cr * du, pw * sc * sr * dv, 1, 0);
      const cv::Vec6d jy(-u * sr + v * cr, sc * (-u * cr - v * sr), -sc * sr * du, pw * sc * cr * dv, 0, 1);
      const double wy = (i == 36 || i == 45) ? kOuterCornerHeightWeight : 1.0;
      JtJ += w * (jx * jx.t() + wy * jy * jy.t());
      Jtr += w * (jx * rx + wy * jy * ry);
    }
    cv::Vec6d step;
    if (!cv::solve(JtJ, Jtr, step, cv::DECOMP_SVD)) break;
    p.scale += step[0], p.roll += step[1], p.yaw += step[2], p.pitch += step[3], p.t.x += step[4], p.t.y += step[5];
    if (std::abs(step[2]) + std::abs(step[3]) + std::abs(step[1]) < 1e-7 && std::abs(step[4]) + std::abs(step[5]) < 1e-4) break;
  }
  return p;
}

std::vector<cv::Point2f> NeutralPose::stabilise(std::span<const cv::Point2f> frame, const RelativePose& p) const {
  const double ca = std::cos(p.yaw), sa = std::sin(p.yaw), cb = std::cos(p.pitch), sb = std::sin(p.pitch);
  const double cr = std::cos(p.roll), sr = std::sin(p.roll), k = 1 / std::max(1e-9, p.scale);
  std::vector<cv::Point2f> out(frame.size());
  for (size_t i = 0; i < frame.size(); ++i) {
    const double dx = frame[i].x - p.t.x, dy = frame[i].y - p.t.y, d = i < depth_.size() ? depth_[i] : 0.0;
    const double u = k * (dx * cr - dy * sr), v = k * (dx * sr + dy * cr);  // R(roll)^T / scale
    out[i] = cv::Point2f(float(centre_.x + (u - d * sa) / ca), float(centre_.y + (v - d * sb) / cb));
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// The tracker

namespace {
const cv::Size kWin(15, 15);
constexpr int kLevels = 3;
const cv::TermCriteria kTerm(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);  // Lucas-Kanade iterations
}  // namespace

struct Tracker::Impl {
  const render::LandmarkDetector& det;
  TrackOptions opt;
  double dt;
  int verify_frames;

  bool tracking = false;
  std::vector<cv::Mat> prev_pyr;
  std::vector<cv::Point2f> lm;     // fused landmarks (unsmoothed): the flow's starting points
  std::vector<cv::Point2f> dense;  // curve points, all curves concatenated
  std::vector<cv::Point2f> dlib_offset;  // fused - dlib at the last frame dlib ran (empty: none yet)
  std::vector<cv::Point2f> disagreement;  // dlib - track, averaged (TrackOptions::drift_seconds)
  float drift_alpha = 1;
  // The shape predictor's box: set by a detection, then moved with the image motion of the
  // rigid landmarks (never derived from the predictor's own output, which would feed back
  // into its next input and drift); re-anchored by each verification's detection.
  cv::Point2f box_c;
  float box_s = 0;
  double iod_ref = 1;              // filter units
  std::vector<OneEuroFilter> filters;
  // The key frame: the pyramid and the landmarks of the frame the face was last detected
  // on (flow_from_key_frame).
  std::vector<cv::Mat> key_pyr;
  std::vector<cv::Point2f> key_lm;
  int64_t frame = 0, since_verify = 0, since_predict = 0;
  int64_t detections = 0, predictions = 0;
  cv::Mat rvec, tvec;

  Impl(const render::LandmarkDetector& d, fap::Rational rate, TrackOptions o) : det(d), opt(std::move(o)) {
    dt = rate.num > 0 && rate.den > 0 ? double(rate.den) / double(rate.num) : 1.0 / 25;
    verify_frames = opt.verify_seconds > 0 ? std::max(1, int(std::lround(opt.verify_seconds / dt))) : 0;
    filters.assign(2 * render::kNumLandmarks, OneEuroFilter(opt.smoothing));
    drift_alpha = opt.drift_seconds > 0 ? float(1 - std::exp(-dt * std::max(1, opt.landmark_interval) / opt.drift_seconds)) : 1.f;
  }

  // dlib leads (TrackOptions::flow_weight) on the inner lip middles (61-63, 65-67), whose
  // flow breaks as the mouth opens and closes over the cavity. (On the jaw line it would
  // follow dlib's chin, which turns with the head where the renderer's stays: shift_jaw then
  // reads the turn, and the carry correction puts it on the lip corners, closed loop
  // stretch r 0.98 -> 0.76.)
  static bool dlib_leads(size_t i) { return (i >= 61 && i <= 63) || (i >= 65 && i <= 67); }
  static bool outer_lip_between_corners(size_t i) { return (i >= 49 && i <= 53) || (i >= 55 && i <= 59); }
  // The points that also flow from the key frame (flow_from_key_frame): the upper outer
  // lip and the eyelids (the eye contours less their corners).
  static bool flows_from_key_frame(size_t i) {
    return (i >= 49 && i <= 53) || (i >= 37 && i <= 47 && i != 39 && i != 42 && i != 45);
  }

  // dlib's landmarks in `box` (stable: LandmarkDetector::stable_landmarks), the
  // inner lips refined on the picture.
  std::vector<cv::Point2f> predict(const cv::Mat& bgr, const cv::Rect& box, bool stable = false) const {
    std::vector<cv::Point2f> d = stable ? det.stable_landmarks(bgr, box) : det.landmarks(bgr, box);
    if (opt.refine_lips) refine_inner_lips(bgr, d);
    return d;
  }

  static cv::Rect square(cv::Point2f c, float side) {
    return {int(std::lround(c.x - side / 2)), int(std::lround(c.y - side / 2)), int(std::lround(side)), int(std::lround(side))};
  }
  void anchor(const cv::Rect& box) {
    box_c = {float(box.x + box.width / 2.0), float(box.y + box.height / 2.0)};
    box_s = float(std::sqrt(double(box.area())));
  }

  void init(const cv::Rect& box, const std::vector<cv::Point2f>& l) {
    anchor(box);
    iod_ref = std::max(1e-3, inter_ocular(l));
    lm = l;
    const render::CurvePoints c = edge_curves(l);
    dense.clear();
    for (const auto& v : c) dense.insert(dense.end(), v.begin(), v.end());
    for (auto& f : filters) f.reset();
    dlib_offset.clear();
    disagreement.clear();
    rvec.release(), tvec.release();
    tracking = true;
    since_verify = since_predict = 0;
  }

  bool detect_and_init(const cv::Mat& bgr) {
    ++detections;
    std::vector<render::DetectedFace> faces = det.detect(bgr);
    if (faces.empty()) {
      tracking = false;
      return false;
    }
    ++predictions;
    // The flow starts from these points and keeps their errors, and the neutral frame's
    // FAPU comes from them: the predictor recentred and averaged over jittered boxes
    // (~30 ms, once per detection). One plain prediction on the detector's box put the
    // default face's lip corners 6 px wide (closed loop MW 9% large: every corner FAP low).
    init(faces[0].box, predict(bgr, faces[0].box, true));
    return true;
  }

  // A detection in a window around the tracked face: is the face still there? Returns the
  // detector's box for it, or an empty rectangle.
  cv::Rect verify(const cv::Mat& bgr, const cv::Rect& box) {
    const int grow = box.width * 2 / 5;
    cv::Rect roi(box.x - grow, box.y - grow, box.width + 2 * grow, box.height + 2 * grow);
    roi &= cv::Rect(0, 0, bgr.cols, bgr.rows);
    if (roi.width < 40 || roi.height < 40) return {};
    for (const render::DetectedFace& f : det.detect(bgr(roi))) {
      const cv::Rect b(f.box.x + roi.x, f.box.y + roi.y, f.box.width, f.box.height);
      const double inter = (b & box).area();
      if (inter > 0.3 * std::min(b.area(), box.area())) return b;
    }
    return {};
  }

  // Phase 1 of a frame: the flow of the landmarks and curve points from the previous frame.
  struct Flow {
    std::vector<cv::Mat> pyr;
    std::vector<cv::Point2f> flow;  // landmarks (failed points moved with the rigid similarity)
    std::vector<cv::Point2f> dense;  // curve points
    std::vector<uchar> dense_ok;
    std::vector<float> fb;  // landmarks: forward-backward error of the flow in pixels (1e9: failed)
    cv::Rect box;
    cv::Point2f box_c;
    float box_s = 0;
    bool lost = false;
  };

  static std::vector<cv::Mat> pyramid(const cv::Mat& bgr) {
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Mat> pyr;
    cv::buildOpticalFlowPyramid(grey, pyr, kWin, kLevels);
    return pyr;
  }

  // `pyr`: the frame's pyramid, when the caller has built it already.
  Flow flow_to(const std::vector<cv::Mat>& from_pyr, const std::vector<cv::Point2f>& from_lm,
               const std::vector<cv::Point2f>& from_dense, cv::Point2f from_box_c, float from_box_s,
               const cv::Mat& bgr, std::vector<cv::Mat> pyr = {}) const {
    Flow r;
    r.pyr = pyr.empty() ? pyramid(bgr) : std::move(pyr);
    if (!tracking) return r;
    const cv::Rect image(0, 0, bgr.cols, bgr.rows);
    const size_t nl = from_lm.size();
    // Two groups, each with its own window: the expression landmarks (brows, lids, lips)
    // with flow_window; the jaw line, the rigid landmarks and the curve points with kWin.
    // The small window follows a feature's own motion where the skin around it moves less
    // (a stretched lip corner, a raised brow: 15 px read 0.6-0.85 of the rendered motion,
    // 9 px 0.8-0.9); the jaw line's weak contour needs the larger one (with 9 px, franck
    // open_jaw vs lip opening r 0.90 instead of 0.92), and so do the rigid landmarks on
    // fast head motion (with 9 px franck lost the face once in 600 frames). So do the nose
    // tip and nostrils: with 9 px the closed loop read FAPs 61-64 better (slopes 0.54-0.62
    // against 0.31-0.50), but franck's tracked FAPs reproduced his real frames worse (feri
    // eval, geometry only, wrinkle-region SSIM 0.7127 -> 0.7028).
    const cv::Size small(opt.flow_window, opt.flow_window);
    auto in_small = [&](size_t i) {
      return i < nl && i >= 17 && std::find(std::begin(kRigid), std::end(kRigid), int(i)) == std::end(kRigid);
    };
    // Points (landmarks first) from pyramid `a` to `b`, each with its group's window; the
    // results in the points' order.
    auto flow = [&](const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b, const std::vector<cv::Point2f>& pts,
                    std::vector<cv::Point2f>& next, std::vector<uchar>& status) {
      std::vector<cv::Point2f> pts_s, pts_l, next_s, next_l;
      for (size_t i = 0; i < pts.size(); ++i) (in_small(i) ? pts_s : pts_l).push_back(pts[i]);
      std::vector<uchar> st_s, st_l;
      std::vector<float> err;
      cv::calcOpticalFlowPyrLK(a, b, pts_s, next_s, st_s, err, small, kLevels, kTerm);
      cv::calcOpticalFlowPyrLK(a, b, pts_l, next_l, st_l, err, kWin, kLevels, kTerm);
      next.resize(pts.size());
      status.resize(pts.size());
      for (size_t i = 0, j_s = 0, j_l = 0; i < pts.size(); ++i)
        if (in_small(i)) next[i] = next_s[j_s], status[i] = st_s[j_s], ++j_s;
        else next[i] = next_l[j_l], status[i] = st_l[j_l], ++j_l;
    };
    std::vector<cv::Point2f> pts = from_lm, next;
    pts.insert(pts.end(), from_dense.begin(), from_dense.end());
    std::vector<uchar> status;
    flow(from_pyr, r.pyr, pts, next, status);
    std::vector<int> good;
    int good_lm = 0;
    for (size_t i = 0; i < next.size(); ++i) status[i] = status[i] && image.contains(cv::Point(next[i]));
    for (size_t i = 0; i < nl; ++i) {
      good_lm += status[i];
      if (status[i] && std::find(std::begin(kRigid), std::end(kRigid), int(i)) != std::end(kRigid)) good.push_back(int(i));
    }
    r.lost = good_lm < int(nl) / 2 || good.size() < 4;
    r.flow.assign(next.begin(), next.begin() + long(nl));
    {
      // Forward-backward check of the landmarks' flow: tracked back to the previous frame, a
      // point that does not land where it started has lost its texture (an opening mouth, a
      // blink, an occlusion) and is handed to dlib in finish().
      std::vector<cv::Point2f> back;
      std::vector<uchar> bst;
      flow(r.pyr, from_pyr, r.flow, back, bst);
      r.fb.assign(nl, 1e9f);
      for (size_t i = 0; i < nl; ++i)
        if (status[i] && bst[i]) r.fb[i] = float(norm(back[i] - from_lm[i]));
    }
    flow_from_key_frame(r, status);
    r.dense.assign(next.begin() + long(nl), next.end());
    r.dense_ok.assign(status.begin() + long(nl), status.end());
    if (!r.lost) {
      const Similarity s = fit_similarity(from_lm, r.flow, good);
      for (size_t i = 0; i < nl; ++i)
        if (!status[i]) r.flow[i] = s(from_lm[i]);
      r.box_c = s(from_box_c);
      r.box_s = float(from_box_s * s.scale());
      // The scale check on the similarity of all the rigid landmarks that tracked: the eye
      // centres' distance (means of the eye contours, with the lids) fell to half in one
      // frame on blinks in franck (three losses in 1200 frames), the nose held.
      const double ratio = s.scale();
      r.lost = ratio < 0.7 || ratio > 1.4;
    }
    if (!r.lost) {
      r.box = square(r.box_c, r.box_s);
      if ((r.box & image).area() < r.box.area() / 2) r.lost = true;
    }
    return r;
  }

  // A verification's detection re-anchors the predictor's box only when the tracked box has
  // drifted from it: dlib's landmarks depend on the box (on a face with a weak outline, a
  // few pixels of box move the jaw line and the eye corners by several pixels), so
  // re-anchoring on the detector's own jitter once a second would step every landmark.
  static void reanchor(Flow& f, const cv::Rect& b) {
    const cv::Point2f c(float(b.x + b.width / 2.0), float(b.y + b.height / 2.0));
    const float side = float(std::sqrt(double(b.area())));
    if (norm(c - f.box_c) > 0.15 * side || std::abs(std::log(side / std::max(1e-3f, f.box_s))) > 0.15) {
      f.box_c = c;
      f.box_s = side;
    }
  }

  // The upper outer lip and the eyelids also flow from the key frame, starting where the
  // flow from the previous frame put them: where that flow passes the forward-backward check
  // and lands within 0.1 IOD, it takes the place of the frame-to-frame flow, which adds a
  // little error at every frame, and loses the lids' texture on a blink. On other tools' real
  // streams (ClosedLoop.OtherToolsFapFiles) that error had carried the upper lip away within
  // seconds: FAP 51's least r 0.16, now 0.89; 55 / 56, 0.44 / 0.21, now 0.83 / 0.88 (second
  // closed loop 0.992 / 0.975 / 0.978, now 0.995 / 0.991 / 0.979); the lids 19 / 21, 0.85 /
  // 0.21, now 0.91 / 0.53. On franck, feri eval (geometry only) SSIM 0.7259 -> 0.7267 with
  // the lip, 0.7292 with the lids too. The cost: the first closed loop's blinks read a little
  // smaller (upper lids slope 0.41 / 0.48 -> 0.38 / 0.43, r 0.983 / 0.986 -> 0.979 / 0.982).
  // Not the lower lip, which stretches over the teeth as it opens: its flow from the key
  // frame then passes the check at the wrong place (xface joy FAP 57 r 0.36 -> -0.05); nor
  // the lip corners, which on a real face fold as they stretch (franck SSIM 0.7228 with
  // them); nor the jaw line (0.7184); the brows gained 0.0005 (0.7297). One pyramid level:
  // the starting point is close.
  void flow_from_key_frame(Flow& r, const std::vector<uchar>& status) const {
    if (key_pyr.empty() || key_lm.size() != r.flow.size()) return;
    const double iod = std::max(1e-3, inter_ocular(r.flow));
    std::vector<size_t> idx;
    std::vector<cv::Point2f> from, to;
    for (size_t i = 0; i < r.flow.size(); ++i)
      if (flows_from_key_frame(i) && status[i]) idx.push_back(i), from.push_back(key_lm[i]), to.push_back(r.flow[i]);
    if (idx.empty()) return;
    const cv::Size win(opt.flow_window, opt.flow_window);
    std::vector<uchar> st, back_st;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(key_pyr, r.pyr, from, to, st, err, win, 1, kTerm, cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<cv::Point2f> back = from;
    cv::calcOpticalFlowPyrLK(r.pyr, key_pyr, to, back, back_st, err, win, 1, kTerm, cv::OPTFLOW_USE_INITIAL_FLOW);
    for (size_t k = 0; k < idx.size(); ++k) {
      cv::Point2f& p = r.flow[idx[k]];
      if (st[k] && back_st[k] && norm(back[k] - from[k]) < opt.fb_limit * iod && norm(to[k] - p) < 0.1 * iod) p = to[k];
    }
  }

  // Phase 3: fuse the flow with dlib's landmarks `d` (empty: flow only), correct the curve
  // points' drift, commit the state and produce the frame's result.
  TrackedFrame finish(Flow& f, const std::vector<cv::Point2f>& d, const cv::Mat& bgr, bool lost) {
    TrackedFrame out;
    if (tracking && !lost) {
      std::vector<cv::Point2f> fused = f.flow;
      if (!d.empty()) {
        const double iod = std::max(1e-3, inter_ocular(d));
        if (disagreement.empty()) disagreement.assign(d.size(), cv::Point2f(0, 0));
        for (size_t i = 0; i < fused.size(); ++i) {
          const double e = norm(f.flow[i] - d[i]) / iod;
          if (dlib_leads(i)) {
            const float w = float(opt.flow_weight * std::max(0.0, 1.0 - e / 0.1));
            fused[i] = f.flow[i] * w + d[i] * (1 - w);
            continue;
          }
          // The flow carries the motion; dlib pulls back only the part of the disagreement
          // beyond its tolerance. A point whose flow failed the check moves as dlib's
          // landmark does: dlib's place plus its offset from the track at the last frame
          // (taking dlib's place itself stepped the point by dlib's bias, several pixels at
          // a stretched lip corner, and the step stayed: closed loop corner r 0.88).
          const double fb0 = opt.fb_limit / 4, fail = std::clamp((f.fb[i] / iod - fb0) / (opt.fb_limit - fb0), 0.0, 1.0);
          const cv::Point2f carried = dlib_offset.empty() ? d[i] : d[i] + dlib_offset[i];
          const cv::Point2f p = f.flow[i] + (carried - f.flow[i]) * float(fail);
          // The drift correction acts on the disagreement averaged over drift_seconds:
          // dlib's landmark jumps by several pixels from one frame to the next where its
          // answer is uncertain (a lip corner on an open mouth), and pulling on a single
          // frame's answer stepped the track by it.
          cv::Point2f& D = disagreement[i];
          D += (d[i] - p - D) * drift_alpha;
          const double ed = norm(D) / iod;
          const double tol = outer_lip_between_corners(i) ? opt.lip_tolerance : opt.dlib_tolerance;
          const double excess = ed > tol ? opt.drift_gain * (ed - tol) / ed : 0.0;
          const cv::Point2f corr = D * float(excess);
          fused[i] = p + corr;
          D -= corr;
        }
      }
      if (!d.empty()) {
        dlib_offset.resize(d.size());
        for (size_t i = 0; i < d.size(); ++i) dlib_offset[i] = fused[i] - d[i];
      }
      // Drift correction: flow points pulled towards the curves of the fused landmarks.
      const render::CurvePoints c = edge_curves(fused);
      const float a = float(opt.curve_correction);
      size_t k = 0;
      for (const auto& v : c)
        for (cv::Point2f q : v) {
          dense[k] = f.dense_ok[k] ? f.dense[k] * (1 - a) + q * a : q;
          ++k;
        }
      lm = std::move(fused);
      box_c = f.box_c, box_s = f.box_s;
    } else {
      out.detected = true;
      if (!detect_and_init(bgr)) {
        prev_pyr = std::move(f.pyr);
        ++frame;
        return out;
      }
      key_pyr = f.pyr;
      key_lm = lm;
    }
    out.found = true;
    out.unsmoothed = lm;
    out.landmarks.resize(lm.size());
    for (size_t i = 0; i < lm.size(); ++i) {
      if (opt.smooth) {
        out.landmarks[i].x = float(filters[2 * i](lm[i].x / iod_ref, dt) * iod_ref);
        out.landmarks[i].y = float(filters[2 * i + 1](lm[i].y / iod_ref, dt) * iod_ref);
      } else {
        out.landmarks[i] = lm[i];
      }
    }
    size_t k = 0;
    for (int c = 0; c < kNumCurves; ++c) {
      out.curves[c].assign(dense.begin() + long(k), dense.begin() + long(k + size_t(kCurves[c].samples)));
      k += size_t(kCurves[c].samples);
    }
    out.pose = pose_from(out.landmarks, bgr.size(), &rvec, &tvec, true);
    prev_pyr = std::move(f.pyr);
    ++frame;
    return out;
  }

  TrackedFrame step(const cv::Mat& bgr) {
    Flow f = flow_to(prev_pyr, lm, dense, box_c, box_s, bgr);
    bool lost = f.lost;
    std::vector<cv::Point2f> d;
    if (tracking && !lost && ++since_predict >= opt.landmark_interval) {
      since_predict = 0;
      ++predictions;
      d = predict(bgr, f.box);
    }
    if (tracking && !lost && verify_frames > 0 && ++since_verify >= verify_frames) {
      since_verify = 0;
      const cv::Rect b = verify(bgr, f.box);
      if (b.empty()) {
        lost = true;
      } else {
        reanchor(f, b);
      }
    }
    return finish(f, d, bgr, lost);
  }

  // The shape predictor's box in the next frame (pyramid `pyr`) from the rigid landmarks'
  // flow alone, as flow_to moves it; `rigid` and the box's centre and side move on with it.
  // False where flow_to would lose the face.
  bool next_box(const std::vector<cv::Mat>& from_pyr, const std::vector<cv::Mat>& pyr, cv::Size size,
                std::vector<cv::Point2f>& rigid, cv::Point2f& c, float& side, cv::Rect& box) const {
    std::vector<cv::Point2f> from, next;
    for (int i : kRigid) from.push_back(rigid[size_t(i)]);
    std::vector<uchar> st;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(from_pyr, pyr, from, next, st, err, kWin, kLevels, kTerm);
    std::vector<int> good;
    const cv::Rect image(0, 0, size.width, size.height);
    for (size_t k = 0; k < from.size(); ++k)
      if (st[k] && image.contains(cv::Point(next[k]))) good.push_back(int(k));
    if (good.size() < 4) return false;
    const Similarity sim = fit_similarity(from, next, good);
    if (sim.scale() < 0.7 || sim.scale() > 1.4) return false;
    for (size_t k = 0; k < from.size(); ++k) rigid[size_t(kRigid[k])] = next[k];
    c = sim(c);
    side = float(side * sim.scale());
    box = square(c, side);
    return (box & image).area() >= box.area() / 2;
  }

  // Several consecutive frames at once, with the same results as step() frame by frame:
  // dlib's shape predictor (the tracker's main cost) runs on all of them in parallel, on
  // boxes moved ahead by the rigid landmarks' flow (next_box); then each frame's flow and
  // fusion run in order as in step(). Where a frame's own box differs from the one moved
  // ahead (the fusion moved the rigid landmarks across a pixel's rounding), its prediction
  // runs again on its own box. Falls back to step() around detections and verifications.
  std::vector<TrackedFrame> step_batch(std::span<const cv::Mat> frames) {
    std::vector<TrackedFrame> out;
    const size_t n = frames.size();
    bool sequential = !tracking || n < 2 || opt.landmark_interval != 1 ||
                      (verify_frames > 0 && since_verify + int64_t(n) >= verify_frames);
    std::vector<std::vector<cv::Mat>> pyr(n);
    std::vector<cv::Rect> boxes(n);
    if (!sequential) {
      std::vector<cv::Point2f> rigid = lm;
      cv::Point2f c = box_c;
      float side = box_s;
      for (size_t k = 0; k < n && !sequential; ++k) {
        pyr[k] = pyramid(frames[k]);
        sequential = !next_box(k == 0 ? prev_pyr : pyr[k - 1], pyr[k], frames[k].size(), rigid, c, side, boxes[k]);
      }
    }
    if (sequential) {
      for (const cv::Mat& m : frames) out.push_back(step(m));
      return out;
    }
    std::vector<std::vector<cv::Point2f>> d(n);
    {
      std::vector<std::future<std::vector<cv::Point2f>>> jobs;
      for (size_t k = 1; k < n; ++k)
        jobs.push_back(std::async(std::launch::async, [&, k] { return predict(frames[k], boxes[k]); }));
      d[0] = predict(frames[0], boxes[0]);
      for (size_t k = 1; k < n; ++k) d[k] = jobs[k - 1].get();
    }
    for (size_t k = 0; k < n; ++k) {
      Flow f = flow_to(prev_pyr, lm, dense, box_c, box_s, frames[k], std::move(pyr[k]));
      if (f.lost) {  // as step() does: a detection, then frame by frame
        out.push_back(finish(f, {}, frames[k], true));
        for (size_t j = k + 1; j < n; ++j) out.push_back(step(frames[j]));
        return out;
      }
      ++predictions, ++since_verify;
      if (f.box != boxes[k]) d[k] = predict(frames[k], f.box);
      out.push_back(finish(f, d[k], frames[k], false));
    }
    return out;
  }
};

Tracker::Tracker(const render::LandmarkDetector& detector, fap::Rational rate, TrackOptions options)
    : impl_(std::make_unique<Impl>(detector, rate, std::move(options))) {}
Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
TrackedFrame Tracker::step(const cv::Mat& bgr) { return impl_->step(bgr); }
std::vector<TrackedFrame> Tracker::step(std::span<const cv::Mat> frames) { return impl_->step_batch(frames); }
int64_t Tracker::detections() const { return impl_->detections; }
int64_t Tracker::predictions() const { return impl_->predictions; }

// ---------------------------------------------------------------------------------------
// Whole videos: decoding on a second thread, tracking on this one.

namespace {

class FrameQueue {
 public:
  explicit FrameQueue(size_t cap) : cap_(cap) {}
  bool push(cv::Mat m) {
    std::unique_lock lk(mu_);
    cv_.wait(lk, [&] { return q_.size() < cap_ || stop_; });
    if (stop_) return false;
    q_.push_back(std::move(m));
    cv_.notify_all();
    return true;
  }
  // False at the end; rethrows the producer's exception.
  bool pop(cv::Mat& m) {
    std::unique_lock lk(mu_);
    cv_.wait(lk, [&] { return !q_.empty() || done_; });
    if (!q_.empty()) {
      m = std::move(q_.front());
      q_.pop_front();
      cv_.notify_all();
      return true;
    }
    if (err_) std::rethrow_exception(err_);
    return false;
  }
  void finish(std::exception_ptr e = nullptr) {
    std::lock_guard lk(mu_);
    done_ = true;
    err_ = e;
    cv_.notify_all();
  }
  void stop() {
    std::lock_guard lk(mu_);
    stop_ = true;
    cv_.notify_all();
  }

 private:
  size_t cap_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<cv::Mat> q_;
  bool done_ = false, stop_ = false;
  std::exception_ptr err_;
};

}  // namespace

namespace {

// A whole video's landmarks smoothed without lag: the tracker's causal one-euro output
// averaged with the same filter run backwards over the unsmoothed landmarks, per run of
// frames between detections (where the tracker restarts its filters). The causal filter
// alone lags 2-3 frames on a lip or lid moving at 0.5 Hz, which the lip FAPs (the lip's
// motion less the jaw's, each lagging on its own rhythm) read as error: second closed
// loop raise_b_midlip_o r 0.70.
void smooth_without_lag(Track& track, const TrackOptions& opt) {
  const double dt = track.rate.num > 0 ? double(track.rate.den) / double(track.rate.num) : 1.0 / 25;
  std::vector<OneEuroFilter> filters(2 * render::kNumLandmarks, OneEuroFilter(opt.smoothing));
  // Near a run's ends one of the two filters has only just started and passes its raw
  // input, while the other is still settling from the far side: the one that just started
  // takes over there (over kEdge frames). Plain halves put half the backward filter's lag
  // on a first frame chosen as the neutral, an offset on every FAP (closed loop outer lip
  // corner 60: mean error -13 -> -31 units).
  constexpr double kEdge = 5;
  const size_t n = track.frames.size();
  for (size_t first = 0; first < n;) {
    const auto usable = [&](size_t i) {
      return track.frames[i].found && track.frames[i].unsmoothed.size() == track.frames[i].landmarks.size();
    };
    if (!usable(first)) {
      ++first;
      continue;
    }
    size_t end = first + 1;  // a run: until a lost frame or a detection (the tracker restarts its filters)
    while (end < n && usable(end) && !track.frames[end].detected) ++end;
    for (auto& flt : filters) flt.reset();
    const double iod = std::max(1e-3, inter_ocular(track.frames[end - 1].unsmoothed));
    for (size_t i = end; i-- > first;) {
      TrackedFrame& f = track.frames[i];
      const double wf = std::min(1.0, double(end - 1 - i) / kEdge), wb = std::min(1.0, double(i - first) / kEdge);
      const double b = wf + wb > 0 ? wb / (wf + wb) : 0.5;
      for (size_t k = 0; k < f.landmarks.size(); ++k) {
        const double bx = filters[2 * k](f.unsmoothed[k].x / iod, dt) * iod;
        const double by = filters[2 * k + 1](f.unsmoothed[k].y / iod, dt) * iod;
        f.landmarks[k] = cv::Point2f(float((1 - b) * f.landmarks[k].x + b * bx), float((1 - b) * f.landmarks[k].y + b * by));
      }
      f.pose = estimate_pose(f.landmarks, track.size);
    }
    first = end;
  }
}

}  // namespace

Track track_video(const std::string& path, const render::LandmarkDetector& detector, const TrackOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<render::VideoReader> reader;
  try {
    reader = std::make_unique<render::VideoReader>(path);
  } catch (const render::VideoError& e) {
    throw TrackError(e.what());
  }
  Track track;
  track.source = path;
  track.rate = reader->rate();
  track.size = reader->size();
  if (track.rate.num <= 0 || track.rate.den <= 0) throw TrackError(path + ": the video has no frame rate");
  int64_t total = reader->frame_count();
  if (options.max_frames >= 0 && (total < 0 || total > options.max_frames)) total = options.max_frames;
  if (total > 0) track.frames.reserve(size_t(total));

  Tracker tracker(detector, track.rate, options);
  const int64_t limit = options.max_frames;
  const size_t batch = size_t(std::max(1, options.batch));
  auto run = [&](auto&& next_frame) {
    std::vector<cv::Mat> frames(batch);
    for (;;) {
      size_t n = 0;
      while (n < batch && (limit < 0 || int64_t(track.frames.size() + n) < limit) && next_frame(frames[n])) ++n;
      if (n == 0) break;
      std::vector<TrackedFrame> res = tracker.step(std::span<const cv::Mat>(frames.data(), n));
      for (size_t k = 0; k < n; ++k) {
        track.lost += !res[k].found;
        if (options.on_frame) options.on_frame(int64_t(track.frames.size()), frames[k], res[k]);
        track.frames.push_back(std::move(res[k]));
        if (options.progress) options.progress(int64_t(track.frames.size()), total);
      }
      if (n < batch) break;
    }
  };
  try {
    if (options.threaded_decode) {
      FrameQueue q(8);
      std::thread producer([&] {
        try {
          int64_t n = 0;
          cv::Mat m;
          while (limit < 0 || n < limit) {
            if (!reader->read(m)) break;
            ++n;
            if (!q.push(m.clone())) break;
          }
          q.finish();
        } catch (...) {
          q.finish(std::current_exception());
        }
      });
      try {
        run([&](cv::Mat& m) { return q.pop(m); });
      } catch (...) {
        q.stop();
        producer.join();
        throw;
      }
      q.stop();
      producer.join();
    } else {
      run([&](cv::Mat& m) { return reader->read(m); });
    }
  } catch (const render::VideoError& e) {
    throw TrackError(e.what());
  }
  if (track.frames.empty()) throw TrackError(path + ": the video has no frames");
  if (track.lost == int64_t(track.frames.size()))
    throw TrackError(path + ": no face found in any of the " + std::to_string(track.frames.size()) + " frames");
  if (options.smooth) smooth_without_lag(track, options);
  track.detections = tracker.detections();
  track.predictions = tracker.predictions();
  track.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return track;
}

// ---------------------------------------------------------------------------------------
// Encoding

namespace {

struct Shape {
  double mouth_open, mouth_width, brow, eye_open;
};
Shape shape_of(std::span<const cv::Point2f> lm) {
  const cv::Point2f er = eye_right(lm), el = eye_left(lm);
  const double iod = std::max(1e-6, norm(el - er));
  const cv::Point2f e = (el - er) * float(1 / iod), u(e.y, -e.x), mid = (er + el) * 0.5f;
  Shape s;
  s.mouth_open = norm(lm[66] - lm[62]) / iod;
  s.mouth_width = norm(lm[54] - lm[48]) / iod;
  double b = 0;
  for (int i = 17; i <= 26; ++i) b += (lm[i] - mid).dot(u);
  s.brow = b / 10 / iod;
  s.eye_open = (norm(lm[37] - lm[41]) + norm(lm[38] - lm[40]) + norm(lm[43] - lm[47]) + norm(lm[44] - lm[46])) / 4 / iod;
  return s;
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

int64_t choose_neutral_frame(const Track& track, double window_seconds) {
  const int64_t window = window_seconds > 0 ? std::max<int64_t>(1, int64_t(std::llround(window_seconds * track.rate.value())))
                                            : int64_t(track.frames.size());
  std::vector<int64_t> cand;
  for (int64_t i = 0; i < int64_t(track.frames.size()) && i < window; ++i)
    if (track.frames[size_t(i)].found) cand.push_back(i);
  if (cand.empty())
    for (int64_t i = 0; i < int64_t(track.frames.size()); ++i)
      if (track.frames[size_t(i)].found) cand.push_back(i);
  if (cand.empty()) throw TrackError(track.source + ": no frame has a face to serve as the neutral frame");
  std::vector<Shape> shapes;
  std::vector<double> mw, br, eo, yaw, pitch, roll;
  for (int64_t i : cand) {
    const TrackedFrame& f = track.frames[size_t(i)];
    shapes.push_back(shape_of(f.landmarks));
    mw.push_back(shapes.back().mouth_width), br.push_back(shapes.back().brow), eo.push_back(shapes.back().eye_open);
    yaw.push_back(f.pose.yaw), pitch.push_back(f.pose.pitch), roll.push_back(f.pose.roll);
  }
  const double m_mw = median(mw), m_br = median(br), m_eo = median(eo);
  const double m_yaw = median(yaw), m_pitch = median(pitch), m_roll = median(roll);
  // The MPEG-4 neutral face has its lips in contact: only the frames among the lowest
  // quarter of the mouth openings compete (with the sum alone, a wider mouth at the median
  // width outscored a closed one by a hair, and the choice moved with the smoothing).
  std::vector<double> open;
  for (const Shape& s : shapes) open.push_back(s.mouth_open);
  std::sort(open.begin(), open.end());
  const double closed = open[(open.size() - 1) / 4];
  int64_t best = cand[0];
  double best_score = 1e300;
  for (size_t k = 0; k < cand.size(); ++k) {
    const Shape& s = shapes[k];
    if (s.mouth_open > closed) continue;
    const HeadPose& p = track.frames[size_t(cand[k])].pose;
    const double score = s.mouth_open + std::abs(s.mouth_width - m_mw) + std::abs(s.brow - m_br) +
                         std::abs(s.eye_open - m_eo) + std::abs(p.yaw - m_yaw) + std::abs(p.pitch - m_pitch) +
                         std::abs(p.roll - m_roll);
    if (score < best_score) best_score = score, best = cand[k];
  }
  return best;
}

std::bitset<fap::kNumFaps> observable_faps() {
  std::bitset<fap::kNumFaps> m;
  for (const fap::FapInfo& f : fap::fap_table()) {
    if (f.axis != fap::Axis::X && f.axis != fap::Axis::Y) continue;
    for (const LandmarkFeaturePoint& p : landmark_feature_points())
      if (p.id == f.feature_point) m.set(size_t(f.number - 1));
  }
  for (int n : {48, 49, 50}) m.set(size_t(n - 1));
  return m;
}

Encoded encode_track(const Track& track, int64_t neutral, bool round) {
  Encoded out;
  if (neutral < 0) neutral = choose_neutral_frame(track);
  if (neutral >= int64_t(track.frames.size()))
    throw TrackError(track.source + ": neutral frame " + std::to_string(neutral) + " is out of range (the video has " +
                     std::to_string(track.frames.size()) + " frames)");
  const TrackedFrame& n = track.frames[size_t(neutral)];
  if (!n.found) throw TrackError(track.source + ": neutral frame " + std::to_string(neutral) + " has no face");
  out.neutral = neutral;
  const fap::FeaturePoints nfp = feature_points_from_landmarks(n.landmarks);
  try {
    out.fapu = fap::compute_fapu(nfp);
  } catch (const std::invalid_argument& e) {
    throw TrackError(track.source + ": neutral frame " + std::to_string(neutral) + ": " + e.what());
  }
  std::optional<NeutralPose> pose;
  try {
    pose.emplace(n.landmarks);
  } catch (const std::exception& e) {
    throw TrackError(track.source + ": " + e.what());
  }
  const std::bitset<fap::kNumFaps> obs = observable_faps();
  const fap::EncodeOptions eo{round};
  // FAPs that carry other feature points with them (the jaw the lower lip, the lids their
  // side points): the renderer adds weight x their displacement to those points, so it is
  // taken off before the points' own FAPs are measured. fap_influences lists a FAP's own
  // point too (weight 1): that one is its measurement, not carried.
  auto carried = [](int k) {
    std::vector<fap::Influence> v;
    for (const fap::Influence& in : fap::fap_influences(k))
      if (in.feature_point != fap::fap_info(k).feature_point) v.push_back(in);
    return v;
  };
  std::vector<std::pair<int, std::vector<fap::Influence>>> carriers;
  for (int k = 1; k <= fap::kNumFaps; ++k)
    if (auto v = carried(k); !v.empty()) carriers.emplace_back(k, std::move(v));
  out.frames.reserve(track.frames.size());
  for (size_t i = 0; i < track.frames.size(); ++i) {
    const TrackedFrame& f = track.frames[i];
    fap::Frame fr;
    if (f.found) {
      const RelativePose rp = pose->fit(f.landmarks);
      // Displacements are measured with the head turn undone through the template depths
      // (NeutralPose::stabilise, the renderer's own model): a turn shifts each point by its
      // depth, which a similarity cannot undo, so yaw leaked into the lip corners (closed
      // loop stretch_l_cornerlip_o r 0.87 with the similarity alone, 0.97 this way). Pitch is
      // held at 0 for this (a second fit): its 2D estimate moves with the expression (on a
      // still head the nose FAPs alone read pitch RMS 750 units), and undoing it put that on
      // every point in front of or behind the rigid points. With the renderer's chin at depth
      // 0.5, franck's tracked FAPs then reproduced his real frames worse (wrinkle-region SSIM
      // 0.7729 -> 0.7613, geometry only), though the jaw under a nod read better (third
      // closed loop open_jaw r 0.85 -> 0.97, franck open_jaw vs lip gap 0.935 -> 0.950).
      const RelativePose turn = pose->fit(f.landmarks, false);
      std::vector<cv::Point2f> stabilised = pose->stabilise(f.landmarks, turn);
      move_towards_lip_bodies(stabilised, n.landmarks);
      fap::FeaturePoints cur = feature_points_from_landmarks(stabilised);
      const fap::Frame first = fap::encode_displacements(nfp, cur, out.fapu, eo);
      for (const auto& [k, influences] : carriers) {
        if (!first.has(k) || !obs.test(size_t(k - 1)) || first.value(k) == 0) continue;
        const fap::Vec3 d = fap::displacement(k, first.value(k), out.fapu);
        for (const fap::Influence& in : influences) {
          auto it = cur.find(in.feature_point);
          if (it == cur.end()) continue;
          it->second.x -= d.x * in.weight, it->second.y -= d.y * in.weight, it->second.z -= d.z * in.weight;
        }
      }
      fr = fap::encode_displacements(nfp, cur, out.fapu, eo);
      for (const auto& c : carriers)
        if (first.has(c.first)) fr.set(c.first, first.value(c.first));
      fr.mask &= obs;
      fr.set(48, fap::encode_rotation(48, rp.pitch, eo));
      fr.set(49, fap::encode_rotation(49, rp.yaw, eo));
      fr.set(50, fap::encode_rotation(50, rp.roll, eo));
    }
    fr.number = int64_t(i);
    out.frames.push_back(fr);
  }
  return out;
}

// ---------------------------------------------------------------------------------------
// Output helpers

std::string curves_json(const Track& track) {
  using nlohmann::json;
  auto r2 = [](float v) { return std::round(double(v) * 100) / 100; };
  json j;
  j["format"] = "feri-curves";
  j["version"] = 1;
  j["source"] = track.source;
  j["rate"] = {{"num", track.rate.num}, {"den", track.rate.den}};
  j["width"] = track.size.width;
  j["height"] = track.size.height;
  j["coordinates"] = "image pixels, x right, y down, pixel centres at integers";
  json names = json::array();
  for (const render::CurveInfo& c : kCurves) names.push_back({{"name", c.name}, {"samples", c.samples}});
  j["curves"] = names;
  json frames = json::array();
  for (size_t i = 0; i < track.frames.size(); ++i) {
    const TrackedFrame& f = track.frames[i];
    json fr = {{"frame", i}, {"found", f.found}};
    if (f.found) {
      json cs = json::object();
      for (int c = 0; c < kNumCurves; ++c) {
        json pts = json::array();
        for (cv::Point2f p : f.curves[size_t(c)]) pts.push_back({r2(p.x), r2(p.y)});
        cs[kCurves[size_t(c)].name] = std::move(pts);
      }
      fr["curves"] = std::move(cs);
      json lm = json::array();
      for (cv::Point2f p : f.landmarks) lm.push_back({r2(p.x), r2(p.y)});
      fr["landmarks"] = std::move(lm);
      fr["pose"] = {{"pitch", f.pose.pitch}, {"yaw", f.pose.yaw}, {"roll", f.pose.roll}};
    }
    frames.push_back(std::move(fr));
  }
  j["frames"] = std::move(frames);
  return j.dump();
}

void draw_overlay(cv::Mat& bgr, const TrackedFrame& f) {
  if (!f.found) {
    cv::putText(bgr, "no face", {8, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 255}, 2, cv::LINE_AA);
    return;
  }
  for (int c = 0; c < kNumCurves; ++c) {
    std::vector<cv::Point> poly;
    for (cv::Point2f p : f.curves[size_t(c)]) poly.emplace_back(int(std::lround(p.x)), int(std::lround(p.y)));
    cv::polylines(bgr, poly, true, render::curve_colour(c), 1, cv::LINE_AA);
  }
  for (cv::Point2f p : f.landmarks) cv::circle(bgr, cv::Point(int(std::lround(p.x)), int(std::lround(p.y))), 1, {0, 255, 0}, -1);
  if (f.detected) cv::putText(bgr, "detect", {8, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 255, 0}, 1, cv::LINE_AA);
}

}  // namespace feri
