#include "render/deform.h"

#include "render/mesh_template.h"
#include "render/tps.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace feri::render {
namespace {

bool is_rotation(int fap) { return fap::fap_info(fap).group == fap::kHeadGroup; }

constexpr float kRingHeadWeight = 0.7f;  // how much of a head rotation the first ring follows (the second: half)

}  // namespace

bool Deformer::ignored(int fap) {
  // The mesh is a frontal picture: no tongue or ears in it, no depth to push along (the
  // thrusts, axis z) and no pupil size (the dilations, IRISD scalings along no axis).
  const fap::FapInfo& f = fap::fap_info(fap);
  return f.group == fap::kTongueGroup || f.group == fap::kEarsGroup || f.axis == fap::Axis::Z ||
         (f.unit == fap::Unit::IRISD && f.axis == fap::Axis::None);
}

Deformer::Deformer(const FaceModel& face) {
  const Mesh& mesh = face.mesh;
  const size_t nv = mesh.vertices.size();
  rest_.resize(nv);
  depth_.resize(nv);
  for (size_t i = 0; i < nv; ++i) {
    rest_[i] = mesh.vertices[i].p;
    depth_[i] = mesh.vertices[i].depth;
  }

  // What each FAP moves, in image pixels per unit of value.
  for (int n = 3; n <= fap::kNumFaps; ++n) {
    if (ignored(n) || is_rotation(n)) continue;
    fap::Vec3 d = fap::displacement(n, 1.0, face.fapu);
    // Face frame (x to the face's left, which is the image's right; y up) to image (y down).
    const float dx = float(d.x), dy = float(-d.y);
    if (dx == 0 && dy == 0) continue;
    for (const fap::Influence& in : fap::fap_influences(n)) {
      int v = mesh.find_feature(in.feature_point);
      if (v >= 0) moves_[n].push_back({v, float(dx * in.weight), float(dy * in.weight)});
    }
  }

  // Controls: feature and border vertices, and the two rings outside the face outline,
  // which hold still for expressions so that only the face region moves (and costs warp
  // time); head rotation still turns them, faded (head_weight_ below).
  const MeshTemplate& tmpl = mesh_template();
  const bool rings = tmpl.vertices.size() == nv;
  auto ring_of = [&](size_t i) { return rings ? tmpl.vertices[i].ring : -1; };
  for (size_t i = 0; i < nv; ++i)
    (mesh.vertices[i].role == VertexRole::Passive && ring_of(i) < 1 ? passive_ : control_).push_back(int(i));

  // Thin-plate spline through the control vertices, solved once: the passive displacements
  // are spline_ (passive x control) times the control displacements. Coordinates are
  // scaled to about unit size for conditioning; a small regulariser keeps coincident
  // control points (closed lips: upper and lower inner lip at one place) solvable.
  const size_t n = control_.size(), m = passive_.size();
  double scale = 1.0 / std::max<double>(1.0, std::max(face.photo.width, face.photo.height));
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(Eigen::Index(n + 3), Eigen::Index(n + 3));
  for (size_t a = 0; a < n; ++a) {
    const cv::Point2f& pa = rest_[size_t(control_[a])];
    for (size_t b = 0; b < n; ++b) {
      const cv::Point2f& pb = rest_[size_t(control_[b])];
      L(Eigen::Index(a), Eigen::Index(b)) = tps_kernel((pa.x - pb.x) * scale, (pa.y - pb.y) * scale);
    }
    L(Eigen::Index(a), Eigen::Index(a)) += 1e-6;
    Eigen::Index r = Eigen::Index(a);
    L(r, Eigen::Index(n)) = L(Eigen::Index(n), r) = 1.0;
    L(r, Eigen::Index(n + 1)) = L(Eigen::Index(n + 1), r) = pa.x * scale;
    L(r, Eigen::Index(n + 2)) = L(Eigen::Index(n + 2), r) = pa.y * scale;
  }
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(Eigen::Index(n + 3), Eigen::Index(n));
  rhs.topRows(Eigen::Index(n)).setIdentity();
  Eigen::MatrixXd W = L.partialPivLu().solve(rhs);  // spline coefficients per unit control displacement
  spline_.assign(m * n, 0.f);
  Eigen::RowVectorXd row(Eigen::Index(n + 3));
  for (size_t i = 0; i < m; ++i) {
    const cv::Point2f& p = rest_[size_t(passive_[i])];
    for (size_t a = 0; a < n; ++a) {
      const cv::Point2f& c = rest_[size_t(control_[a])];
      row(Eigen::Index(a)) = tps_kernel((p.x - c.x) * scale, (p.y - c.y) * scale);
    }
    row(Eigen::Index(n)) = 1.0;
    row(Eigen::Index(n + 1)) = p.x * scale;
    row(Eigen::Index(n + 2)) = p.y * scale;
    Eigen::RowVectorXd coeff = row * W;
    for (size_t a = 0; a < n; ++a) spline_[i * n + a] = float(coeff(Eigen::Index(a)));
  }

  // Head rotation weight: 1 on feature vertices, 0 on the border, the spline in between.
  head_weight_.assign(nv, 0.f);
  std::vector<float> cw(n);
  for (size_t a = 0; a < n; ++a) {
    const size_t v = size_t(control_[a]);
    cw[a] = mesh.vertices[v].role == VertexRole::Border ? 0.f
            : ring_of(v) == 1                          ? kRingHeadWeight
            : ring_of(v) == 2                          ? kRingHeadWeight / 2
                                                       : 1.f;
    head_weight_[v] = cw[a];
  }
  for (size_t i = 0; i < m; ++i) {
    float w = 0;
    for (size_t a = 0; a < n; ++a) w += spline_[i * n + a] * cw[a];
    head_weight_[size_t(passive_[i])] = std::clamp(w, 0.f, 1.f);
  }

  hold_canthal_skin(face);
  // The head pivot (MPEG-4 point 7.1, the top of the spine) is not on a frontal photo's
  // mesh: take the point below the eyes' midpoint at the chin's height.
  auto fp = [&](const char* id, cv::Point2f fallback) {
    auto it = face.feature_points.find(id);
    return it != face.feature_points.end() ? it->second : fallback;
  };
  cv::Point2f centre(face.photo.width / 2.f, face.photo.height / 2.f);
  cv::Point2f eyes = (fp("3.5", centre) + fp("3.6", centre)) * 0.5f;
  cv::Point2f chin = fp("2.1", centre);
  pivot_ = {eyes.x, chin.y};
}

// The brows lift the skin above the eyes, not the skin at the eye corners' level, which the
// lateral canthal tendons hold to the bone. The spline alone carries much of a brow raise
// to the skin just beside and below the (still) outer eye corners, shearing the skin round
// the corner. So the brows' share of each passive vertex's motion fades to zero from
// kCanthalBand of the brows' height above the line through the outer eye corners down to
// that line (smoothstep), and stays zero below it.
void Deformer::hold_canthal_skin(const FaceModel& face) {
  constexpr double kCanthalBand = 0.3;
  auto l = face.feature_points.find("3.7"), r = face.feature_points.find("3.8");
  if (l == face.feature_points.end() || r == face.feature_points.end() || l->second.x == r->second.x) return;
  const cv::Point2f a = l->second, b = r->second;
  auto line_y = [&](float x) { return a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x); };
  std::vector<char> brow(rest_.size(), 0);  // the vertices the eyebrow FAPs (group 4) move
  for (int k = 3; k <= fap::kNumFaps; ++k)
    if (fap::fap_info(k).group == fap::kEyebrowsGroup)
      for (const Move& mv : moves_[k]) brow[size_t(mv.vertex)] = 1;
  double height = 0;
  int nb = 0;
  for (size_t v = 0; v < rest_.size(); ++v)
    if (brow[v]) height += line_y(rest_[v].x) - rest_[v].y, ++nb;
  if (nb == 0 || height <= 0) return;
  height /= nb;
  const size_t n = control_.size();
  for (size_t i = 0; i < passive_.size(); ++i) {
    const cv::Point2f& p = rest_[size_t(passive_[i])];
    const double t = std::clamp((line_y(p.x) - p.y) / (kCanthalBand * height), 0.0, 1.0);
    const float keep = float(t * t * (3 - 2 * t));
    for (size_t c = 0; c < n; ++c)
      if (brow[size_t(control_[c])]) spline_[i * n + c] *= keep;
  }
}

Deformer::Deformer(Deformer&&) noexcept = default;
Deformer& Deformer::operator=(Deformer&&) noexcept = default;
Deformer::~Deformer() = default;

void Deformer::deform(const fap::Frame& f, std::vector<cv::Point2f>& out) const {
  const size_t nv = rest_.size();
  out.assign(rest_.begin(), rest_.end());
  std::vector<cv::Point2f> disp(nv, cv::Point2f(0, 0));
  for (int n = 3; n <= fap::kNumFaps; ++n) {
    const float v = float(f.value(n));
    if (v == 0) continue;
    for (const Move& mv : moves_[n]) disp[size_t(mv.vertex)] += cv::Point2f(mv.dx * v, mv.dy * v);
  }
  const size_t n = control_.size();
  for (size_t i = 0; i < passive_.size(); ++i) {
    const float* row = &spline_[i * n];
    float x = 0, y = 0;
    for (size_t a = 0; a < n; ++a) {
      const cv::Point2f& d = disp[size_t(control_[a])];
      x += row[a] * d.x;
      y += row[a] * d.y;
    }
    // Far from the moving points the spline leaves hundredths of a pixel: snap those to
    // zero, so the warper skips every triangle that does not visibly move (the background).
    constexpr float kStill = 1.f / 64;
    if (std::fabs(x) < kStill && std::fabs(y) < kStill) x = y = 0;
    disp[size_t(passive_[i])] = {x, y};
  }
  for (size_t i = 0; i < nv; ++i) out[i] += disp[i];

  // Head rotation about the pivot (angles in radians; FAP directions from spec/faps.tsv:
  // pitch positive down, yaw positive to the face's left = the image's right, roll positive
  // to the face's right = counter-clockwise on screen).
  const fap::FapGroup& head = fap::fap_group(fap::kHeadGroup);  // head_pitch, head_yaw, head_roll
  const double pitch = f.value(head.first) * fap::Fapu::au, yaw = f.value(head.first + 1) * fap::Fapu::au,
               roll = f.value(head.first + 2) * fap::Fapu::au;
  if (pitch == 0 && yaw == 0 && roll == 0) return;
  const float cy = float(std::cos(yaw)), sy = float(std::sin(yaw));
  const float cp = float(std::cos(pitch)), sp = float(std::sin(pitch));
  const float cr = float(std::cos(roll)), sr = float(std::sin(roll));
  for (size_t i = 0; i < nv; ++i) {
    const float w = head_weight_[i];
    if (w == 0) continue;
    const cv::Point2f q = out[i] - pivot_;
    const float d = depth_[i];
    // Weak perspective: yaw and pitch shift each vertex by its depth and shorten the rest.
    float x = q.x * cy + d * sy;
    float y = q.y * cp + d * sp;
    cv::Point2f r(x * cr + y * sr, -x * sr + y * cr);
    out[i] += (r - q) * w;
  }
}

std::vector<cv::Point2f> Deformer::deform(const fap::Frame& f) const {
  std::vector<cv::Point2f> out;
  deform(f, out);
  return out;
}

}  // namespace feri::render
