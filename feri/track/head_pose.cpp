#include "feri/track/head_pose.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "render/face_model.h"
#include "render/mesh_template.h"

namespace feri {
namespace {

using namespace landmark_geometry;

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

}  // namespace

std::span<const int> rigid_landmarks() { return kRigid; }

double inter_ocular(std::span<const cv::Point2f> lm) { return norm(eye_left(lm) - eye_right(lm)); }

HeadPose estimate_pose(std::span<const cv::Point2f> lm, cv::Size image) {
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
  if (!cv::solvePnP(obj, img, K, cv::noArray(), r, t, false, cv::SOLVEPNP_SQPNP)) return p;
  cv::Matx33d R;
  cv::Rodrigues(r, R);
  // The face's forward direction (towards the camera: -z in the model) in camera coordinates.
  const cv::Vec3d fwd(-R(0, 2), -R(1, 2), -R(2, 2));
  p.yaw = std::atan2(fwd[0], -fwd[2]);                    // nose towards the image's right = face's left
  p.pitch = std::asin(std::clamp(fwd[1], -1.0, 1.0));     // nose down
  return p;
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

namespace {

// The template's depth at p (template coordinates), interpolated in the triangle that holds
// it (the border has no depth: it never turns); false outside every triangle.
bool template_depth_at(const render::MeshTemplate& t, cv::Point2d p, double& depth) {
  for (const render::Triangle& tri : t.triangles) {
    const render::TemplateVertex &a = t.vertices[size_t(tri.v[0])], &b = t.vertices[size_t(tri.v[1])],
                                 &c = t.vertices[size_t(tri.v[2])];
    if (a.role == render::VertexRole::Border || b.role == render::VertexRole::Border || c.role == render::VertexRole::Border)
      continue;
    const cv::Point2d ab = b.p - a.p, ac = c.p - a.p, ap = p - a.p;
    const double det = ab.x * ac.y - ab.y * ac.x;
    if (std::abs(det) < 1e-12) continue;
    const double u = (ap.x * ac.y - ap.y * ac.x) / det, v = (ab.x * ap.y - ab.y * ap.x) / det;
    if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) continue;
    depth = a.depth + u * (b.depth - a.depth) + v * (c.depth - a.depth);
    return true;
  }
  return false;
}

// The mean template depth over a square of side `side` (template units) centred on p: the
// flow of a landmark follows the mean motion of its window, and a turn or a nod moves each
// point of the picture by its own depth, so that is the depth the landmark moves by.
double window_depth(const render::MeshTemplate& t, cv::Point2d p, double side, double at_p) {
  constexpr int n = 7;  // samples per side
  double sum = 0;
  int count = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double d;
      const cv::Point2d q = p + cv::Point2d((i / (n - 1.0) - 0.5) * side, (j / (n - 1.0) - 0.5) * side);
      if (template_depth_at(t, q, d)) sum += d, ++count;
    }
  return count > 0 ? sum / count : at_p;
}

}  // namespace

NeutralPose::NeutralPose(std::span<const cv::Point2f> neutral, std::span<const int> windows)
    : neutral_(neutral.begin(), neutral.end()) {
  if (neutral.size() != size_t(render::kNumLandmarks)) throw std::invalid_argument("expected 68 landmarks");
  if (!windows.empty() && windows.size() != neutral.size()) throw std::invalid_argument("expected 68 flow windows");
  const render::MeshTemplate& t = render::mesh_template();
  // The template's depths scaled as the renderer's fit scales them (render/fit.cpp): by the
  // similarity from the template's landmark vertices to the landmarks, not by the eye
  // centres' distance, which is not the fit's scale and would read yaw small.
  std::vector<cv::Point2f> from, to;
  for (const render::TemplateVertex& v : t.vertices)
    if (v.landmark >= 0 && v.landmark < render::kNumLandmarks)
      from.emplace_back(float(v.p.x), float(v.p.y)), to.push_back(neutral[size_t(v.landmark)]);
  const double scale = from.size() >= 2 ? fit_similarity(from, to).scale() : inter_ocular(neutral);
  depth_.assign(neutral.size(), 0.f);
  for (const render::TemplateVertex& v : t.vertices) {
    if (v.landmark < 0 || v.landmark >= render::kNumLandmarks) continue;
    const size_t i = size_t(v.landmark);
    // Window depths on the pose's points only: the flow follows its window's mean motion, so
    // with the point's own depth a nod or a turn reads small. The expression landmarks keep
    // theirs: window depths there read the jaw and the lower lip worse on real motion (the
    // jaw line's window reaches past the outline, onto a neck that does not turn).
    const bool rigid = is_pose_point(i);
    const int w = windows.empty() || !rigid ? 0 : windows[i];
    depth_[i] = float(scale * (w > 0 ? window_depth(t, v.p, w / scale, v.depth) : v.depth));
  }
  for (int i : kPose) centre_ += cv::Point2d(neutral[size_t(i)]);
  centre_ *= 1.0 / double(std::size(kPose));
}

cv::Point2f NeutralPose::apply(const RelativePose& p, size_t i, cv::Point2f q) const {
  const double x = q.x - centre_.x, y = q.y - centre_.y, d = depth_[i];
  const double u = x * std::cos(p.yaw) + d * std::sin(p.yaw), v = y * std::cos(p.pitch) + d * std::sin(p.pitch);
  const double cr = std::cos(p.roll), sr = std::sin(p.roll);
  return {float(p.scale * (u * cr + v * sr) + p.t.x), float(p.scale * (-u * sr + v * cr) + p.t.y)};
}

// The outer eye corners count for 0.3 in the pose fit: they follow the lids and the skin
// above the corner (which a brow raise lifts) in the flow, in height, and in a blink also
// sideways (a closing lid drags the corner inwards, which would read as a turn); at full
// weight a brow raise reads as pitch and yaw, at 0
// the pose loses the lower lids' support.
constexpr double kOuterCornerWeight = 0.3;

RelativePose NeutralPose::fit(std::span<const cv::Point2f> frame) const {
  if (frame.size() != neutral_.size()) throw std::invalid_argument("expected 68 landmarks");
  // Start from the similarity of the rigid landmarks (angle() is clockwise on screen).
  const Similarity sim = fit_similarity(neutral_, frame, kPose);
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
    for (int i : kPose) {
      const double x = neutral_[size_t(i)].x - centre_.x, y = neutral_[size_t(i)].y - centre_.y, d = depth_[size_t(i)];
      const double u = x * ca + d * sa, v = y * cb + d * sb;
      const double px = sc * (u * cr + v * sr) + p.t.x, py = sc * (-u * sr + v * cr) + p.t.y;
      const double rx = frame[size_t(i)].x - px, ry = frame[size_t(i)].y - py;
      const double e = std::hypot(rx, ry), w = e > huber ? huber / e : 1.0;
      const double du = -x * sa + d * ca, dv = -y * sb + d * cb;
      // d(px, py) / d(scale, roll, yaw, pitch, tx, ty)
      const cv::Vec6d jx(u * cr + v * sr, sc * (-u * sr + v * cr), sc * cr * du, sc * sr * dv, 1, 0);
      const cv::Vec6d jy(-u * sr + v * cr, sc * (-u * cr - v * sr), -sc * sr * du, sc * cr * dv, 0, 1);
      const double wy = (i == 36 || i == 45) ? kOuterCornerWeight : 1.0;
      JtJ += w * wy * (jx * jx.t() + jy * jy.t());
      Jtr += w * wy * (jx * rx + jy * ry);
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

}  // namespace feri
