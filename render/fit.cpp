#include "render/fit.h"

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <chrono>
#include <memory>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "render/curves.h"
#include "render/image_io.h"
#include "render/mesh_template.h"
#include "render/similarity.h"

namespace feri::render {
namespace {

using Grid = ceres::Grid2D<double, 1>;
using Interp = ceres::BiCubicInterpolator<Grid>;

// Weights of the refinement, in pixels of landmark residual they are worth.
constexpr double kHuberIod = 0.03;     // landmark residuals beyond 3% IOD count linearly
constexpr double kLaplacian = 0.4;     // keep the template's local shape
constexpr double kSymmetry = 0.15;     // passive vertices mirror each other about the midline
constexpr double kEdge = 1.5;          // contour vertices onto strong image gradients
constexpr double kPupilRadiusIod = 0.08;

// An affine map x -> M x + t.
struct Affine {
  cv::Matx22d M = cv::Matx22d::eye();
  cv::Vec2d t;
  cv::Point2d operator()(cv::Point2d p) const {
    const cv::Vec2d q = M * cv::Vec2d(p.x, p.y) + t;
    return {q[0], q[1]};
  }
};

// Least-squares affine map of `from` onto `to`.
Affine fit_affine(const std::vector<cv::Point2d>& from, const std::vector<cv::Point2d>& to) {
  cv::Point2d mf, mt;
  for (size_t i = 0; i < from.size(); ++i) mf += from[i], mt += to[i];
  mf /= double(from.size()), mt /= double(to.size());
  cv::Matx22d pp = cv::Matx22d::zeros(), qp = cv::Matx22d::zeros();
  for (size_t i = 0; i < from.size(); ++i) {
    const cv::Vec2d p(from[i] - mf), q(to[i] - mt);
    pp += p * p.t(), qp += q * p.t();
  }
  Affine a;
  a.M = qp * pp.inv();
  a.t = cv::Vec2d(mt) - a.M * cv::Vec2d(mf);
  return a;
}

struct LandmarkCost {
  cv::Point2d target;
  template <typename T>
  bool operator()(const T* v, T* r) const {
    r[0] = v[0] - target.x;
    r[1] = v[1] - target.y;
    return true;
  }
};

// w * (v_i - mean(v_j) - d): linear, so the Jacobian is written out.
class LaplacianCost : public ceres::CostFunction {
 public:
  LaplacianCost(int neighbours, cv::Point2d d, double w) : n_(neighbours), d_(d), w_(w) {
    set_num_residuals(2);
    for (int k = 0; k <= n_; ++k) mutable_parameter_block_sizes()->push_back(2);
  }
  bool Evaluate(double const* const* p, double* r, double** J) const override {
    double mx = 0, my = 0;
    for (int k = 1; k <= n_; ++k) mx += p[k][0], my += p[k][1];
    r[0] = w_ * (p[0][0] - mx / n_ - d_.x);
    r[1] = w_ * (p[0][1] - my / n_ - d_.y);
    if (J)
      for (int k = 0; k <= n_; ++k)
        if (J[k]) {
          const double g = k == 0 ? w_ : -w_ / n_;
          J[k][0] = g, J[k][1] = 0, J[k][2] = 0, J[k][3] = g;
        }
    return true;
  }

 private:
  int n_;
  cv::Point2d d_;
  double w_;
};

// Mirror pair in the face's own axes (the placement undone, in pixels): u_a.x = -u_b.x, u_a.y = u_b.y.
struct SymmetryCost {
  cv::Matx22d L;  // pixels -> face axes, scaled to stay in pixels
  double tx, ty, w;
  template <typename T>
  void local(const T* v, T* u) const {
    const T x = v[0] - tx, y = v[1] - ty;
    u[0] = L(0, 0) * x + L(0, 1) * y;
    u[1] = L(1, 0) * x + L(1, 1) * y;
  }
  template <typename T>
  bool operator()(const T* va, const T* vb, T* r) const {
    T ua[2], ub[2];
    local(va, ua), local(vb, ub);
    r[0] = w * (ua[0] + ub[0]);
    r[1] = w * (ua[1] - ub[1]);
    return true;
  }
};
struct MidlineCost {
  SymmetryCost m;
  template <typename T>
  bool operator()(const T* v, T* r) const {
    T u[2];
    m.local(v, u);
    r[0] = m.w * u[0];
    return true;
  }
};

// w * (1 - edge strength) at the vertex; strength in [0, 1) from the interpolated gradient.
struct EdgeCost {
  const Interp* edges;
  double w;
  template <typename T>
  bool operator()(const T* v, T* r) const {
    T g;
    edges->Evaluate(v[1], v[0], &g);
    r[0] = w * (1.0 - g);
    return true;
  }
};

// The pupil as a dark disc: mean brightness at 19 points of a disc, plus a weak pull home.
constexpr int kDiscSamples = 19;
struct PupilCost {
  const Interp* grey;
  double radius;
  template <typename T>
  bool operator()(const T* c, T* r) const {
    int k = 0;
    for (int ring = 0; ring <= 2; ++ring) {
      const int n = ring == 0 ? 1 : 6 * ring;
      for (int i = 0; i < n; ++i, ++k) {
        const double a = 2 * M_PI * i / n, d = radius * ring / 2;
        grey->Evaluate(c[1] + d * std::sin(a), c[0] + d * std::cos(a), &r[k]);
        r[k] /= std::sqrt(double(kDiscSamples));
      }
    }
    return true;
  }
};
struct HomeCost {
  cv::Point2d home;
  double w;
  template <typename T>
  bool operator()(const T* c, T* r) const {
    r[0] = w * (c[0] - home.x);
    r[1] = w * (c[1] - home.y);
    return true;
  }
};

cv::Mat to_double(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  return d;
}

std::string describe_faces(const std::vector<DetectedFace>& faces) {
  std::ostringstream o;
  for (size_t i = 0; i < faces.size(); ++i) {
    const cv::Rect& b = faces[i].box;
    o << (i ? ", " : "") << "#" << i << " at (" << b.x << "," << b.y << ") " << b.width << "x" << b.height;
  }
  return o.str();
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// 1. Which face: the one asked for, or the only one (or the largest when allowed).
size_t pick_face(const std::vector<DetectedFace>& faces, const std::string& name, const FitOptions& opt) {
  if (faces.empty()) throw FitError(name + ": no face found");
  if (opt.face) {
    if (*opt.face < 0 || size_t(*opt.face) >= faces.size())
      throw FitError(name + ": --face " + std::to_string(*opt.face) + " but " + std::to_string(faces.size()) +
                     " face(s) found: " + describe_faces(faces));
    return size_t(*opt.face);
  }
  if (faces.size() > 1 && !opt.largest)
    throw FitError(name + ": " + std::to_string(faces.size()) + " faces found (" + describe_faces(faces) +
                   "); choose one with --face N or --largest");
  return 0;
}

// 2. The template placed on the landmarks: each vertex's landmark target, the placement and
// the vertices it puts in the photo, the ones the refinement moves.
struct Placement {
  std::vector<cv::Point2d> target;  // landmark (or landmark mean) target per vertex
  std::vector<bool> has_target;
  Similarity sim;
  double iod = 0;  // the template's IOD is 1
  Affine place;
  std::vector<std::array<double, 2>> x;  // vertex positions, refined in place
  std::vector<bool> free;                // inside and on the outline; rings and border follow
};

Placement place_template(const MeshTemplate& tm, const std::vector<cv::Point2f>& landmarks) {
  const int nv = int(tm.vertices.size());
  Placement p;
  std::vector<cv::Point2d> from, to;
  p.target.resize(nv);
  p.has_target.assign(nv, false);
  for (int i = 0; i < nv; ++i) {
    const TemplateVertex& v = tm.vertices[i];
    if (v.landmark >= 0) {
      p.target[i] = landmarks[v.landmark];
      p.has_target[i] = true;
      from.push_back(v.p), to.push_back(p.target[i]);
    } else if (!v.landmark_mean.empty()) {
      for (int l : v.landmark_mean) p.target[i] += cv::Point2d(landmarks[l]);
      p.target[i] /= double(v.landmark_mean.size());
      p.has_target[i] = true;
    }
  }
  p.sim = fit_similarity(from, to);
  p.iod = p.sim.scale();
  // The mesh is placed by the affine map that best fits the landmarks (the similarity
  // for the scale): passive vertices then follow an affine change of the photo exactly.
  p.place = fit_affine(from, to);
  p.x.resize(nv);
  p.free.resize(nv);
  for (int i = 0; i < nv; ++i) {
    p.free[i] = tm.vertices[i].ring <= 0;
    const cv::Point2d q = p.place(tm.vertices[i].p);
    p.x[i] = {q.x, q.y};
  }
  return p;
}

// What the refinement reads from the photo: edge strength in [0, 1) for the contours, and a
// smoothed grey image for the pupils, each with its bicubic interpolator.
struct ImageTerms {
  cv::Mat strength, eye_grey;  // CV_64F
  Grid edge_grid, grey_grid;
  Interp edge, grey;
  ImageTerms(cv::Mat s, cv::Mat g)
      : strength(std::move(s)),
        eye_grey(std::move(g)),
        edge_grid(strength.ptr<double>(), 0, strength.rows, 0, strength.cols),
        grey_grid(eye_grey.ptr<double>(), 0, eye_grey.rows, 0, eye_grey.cols),
        edge(edge_grid),
        grey(grey_grid) {}
  ImageTerms(const ImageTerms&) = delete;
  ImageTerms& operator=(const ImageTerms&) = delete;
};

std::unique_ptr<ImageTerms> image_terms(const cv::Mat& bgr, cv::Rect face_box, double iod) {
  cv::Mat grey8, grey;
  cv::cvtColor(bgr, grey8, cv::COLOR_BGR2GRAY);
  grey8.convertTo(grey, CV_32F, 1.0 / 255);
  cv::Mat smooth, gx, gy, mag;
  cv::GaussianBlur(grey, smooth, cv::Size(), std::max(1.0, 0.012 * iod));
  cv::Sobel(smooth, gx, CV_32F, 1, 0);
  cv::Sobel(smooth, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, mag);
  const cv::Rect roi = face_box & cv::Rect(0, 0, bgr.cols, bgr.rows);
  const double k = 2 * cv::mean(mag(roi))[0] + 1e-6;
  cv::Mat strength = to_double(mag / (mag + k));
  cv::Mat eye_grey;
  cv::GaussianBlur(grey, eye_grey, cv::Size(), std::max(0.8, 0.01 * iod));
  return std::make_unique<ImageTerms>(std::move(strength), to_double(eye_grey));
}

// 3. Refinement with Ceres: landmarks (robust), the template's local shape, symmetry where
// the photo says little, and contour vertices onto strong gradients.
void add_shape_terms(ceres::Problem& problem, const MeshTemplate& tm, Placement& p) {
  const int nv = int(tm.vertices.size());
  std::vector<std::set<int>> nb(nv);
  for (const Triangle& t : tm.triangles)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        if (a != b && p.free[t.v[a]] && p.free[t.v[b]]) nb[t.v[a]].insert(t.v[b]);
  for (int i = 0; i < nv; ++i) {
    if (!p.free[i] || nb[i].empty()) continue;
    cv::Point2d mean;
    std::vector<double*> blocks{p.x[i].data()};
    for (int j : nb[i]) mean += cv::Point2d(p.x[j][0], p.x[j][1]), blocks.push_back(p.x[j].data());
    const cv::Point2d d = cv::Point2d(p.x[i][0], p.x[i][1]) - mean / double(nb[i].size());
    problem.AddResidualBlock(new LaplacianCost(int(nb[i].size()), d, kLaplacian), nullptr, blocks);
  }
  const SymmetryCost sym{p.place.M.inv() * p.iod, p.place.t[0], p.place.t[1], kSymmetry};
  for (int i = 0; i < nv; ++i) {
    const TemplateVertex& v = tm.vertices[i];
    // Only where the photo says little (forehead, cheeks): next to landmarks the face's
    // own asymmetry wins, and a symmetric pull there would fold triangles.
    if (!p.free[i] || p.has_target[i] || v.mirror < 0) continue;
    auto near_landmark = [&](int j) {
      for (int q : nb[j])
        if (p.has_target[q]) return true;
      return false;
    };
    if (near_landmark(i) || near_landmark(v.mirror)) continue;
    if (v.mirror == i)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<MidlineCost, 1, 2>(new MidlineCost{sym}), nullptr,
                               p.x[i].data());
    else if (v.mirror > i && p.free[v.mirror] && !p.has_target[v.mirror])
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SymmetryCost, 2, 2, 2>(new SymmetryCost(sym)), nullptr,
                               p.x[i].data(), p.x[v.mirror].data());
  }
}

void refine(const MeshTemplate& tm, const ImageTerms& image, const FitOptions& opt, Placement& p, FitDiagnostics& fit) {
  const int nv = int(tm.vertices.size());
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  for (int i = 0; i < nv; ++i)
    if (p.free[i]) problem.AddParameterBlock(p.x[i].data(), 2);
  for (int i = 0; i < nv; ++i)
    if (p.free[i] && p.has_target[i])
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<LandmarkCost, 2, 2>(new LandmarkCost{p.target[i]}),
                               new ceres::HuberLoss(kHuberIod * p.iod), p.x[i].data());
  add_shape_terms(problem, tm, p);
  if (opt.refine)
    for (int i = 0; i < nv; ++i) {
      const int l = tm.vertices[i].landmark;
      const bool contour = (l >= 0 && l <= 26) || (l >= 48 && l <= 59);  // jaw, brows, outer lips
      if (contour)
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<EdgeCost, 1, 2>(new EdgeCost{&image.edge, kEdge}),
                                 nullptr, p.x[i].data());
    }

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.max_num_iterations = opt.refine ? 50 : 0;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  fit.initial_cost = summary.initial_cost;
  fit.final_cost = summary.final_cost;
  fit.ceres_iterations = int(summary.iterations.size()) - 1;
}

int vertex_of_landmark(const MeshTemplate& tm, int l) {
  for (int i = 0; i < int(tm.vertices.size()); ++i)
    if (tm.vertices[i].landmark == l) return i;
  return -1;
}

// 4. The mesh: refined inside (kept in the photo), rings and border placed from the refined
// outline. Returns the vertex positions; `clamped` says whether the photo's edge cut any.
std::vector<cv::Point2f> build_mesh(const MeshTemplate& tm, const Placement& p, cv::Size image, FaceModel& m,
                                    bool& clamped) {
  const int nv = int(tm.vertices.size());
  const double W = image.width - 1, H = image.height - 1;
  auto clamp_in = [&](cv::Point2d q) {
    cv::Point2d c(std::clamp(q.x, 0.0, W), std::clamp(q.y, 0.0, H));
    if (c != q) clamped = true;
    return c;
  };
  std::vector<cv::Point2f> pos(nv);
  for (int i = 0; i < nv; ++i)
    if (p.free[i]) pos[i] = cv::Point2f(clamp_in({p.x[i][0], p.x[i][1]}));
  // dlib often lets the inner lips of a closed mouth touch or cross; keep the lower lip a
  // hair below the upper one (along the face's own down axis) so no mouth triangle folds.
  const cv::Point2d down(-p.sim.b / p.iod, p.sim.a / p.iod);
  for (auto [up, lo] : {std::pair{61, 67}, {62, 66}, {63, 65}}) {
    cv::Point2f& u = pos[vertex_of_landmark(tm, up)];
    cv::Point2f& l = pos[vertex_of_landmark(tm, lo)];
    const double gap = cv::Point2d(l - u).dot(down), min_gap = 0.01 * p.iod;
    if (gap < min_gap) {
      const cv::Point2f shift(down * ((min_gap - gap) / 2));
      u -= shift, l += shift;
    }
  }
  place_outer_vertices(tm, pos, image);
  m.mesh.template_name = tm.name;
  m.mesh.template_version = tm.version;
  m.mesh.triangles = tm.triangles;
  m.mesh.curves = tm.curves;
  for (int i = 0; i < nv; ++i) {
    const TemplateVertex& v = tm.vertices[i];
    m.mesh.vertices.push_back({pos[i], v.role, v.fp, v.landmark, float(v.depth * p.iod)});
  }
  int folded = 0;
  for (const Triangle& t : m.mesh.triangles) folded += m.mesh.signed_area2(t) <= 0;
  if (folded)
    m.fit.warnings.push_back(std::to_string(folded) +
                             " mesh triangle(s) fold over: the face is unusual or too close to the image border");
  return pos;
}

// 5. Pupils as dark discs, starting from the eye centres; kept only inside the eye.
cv::Point2f find_pupil(const MeshTemplate& tm, const std::vector<cv::Point2f>& pos, int first_landmark,
                       const ImageTerms& image, double iod, bool refine) {
  std::vector<cv::Point> eye;
  cv::Point2d home;
  for (int l = first_landmark; l < first_landmark + 6; ++l) {
    const int vi = vertex_of_landmark(tm, l);
    home += cv::Point2d(pos[vi]) / 6.0;
    eye.emplace_back(cv::Point(pos[vi]));
  }
  std::array<double, 2> c{home.x, home.y};
  if (refine) {
    ceres::Problem pp;
    const double r = kPupilRadiusIod * iod;
    pp.AddResidualBlock(new ceres::AutoDiffCostFunction<PupilCost, kDiscSamples, 2>(new PupilCost{&image.grey, r}),
                        nullptr, c.data());
    pp.AddResidualBlock(new ceres::AutoDiffCostFunction<HomeCost, 2, 2>(new HomeCost{home, 0.3 / (0.15 * iod)}),
                        nullptr, c.data());
    ceres::Solver::Options eo;
    eo.linear_solver_type = ceres::DENSE_QR;
    eo.max_num_iterations = 20;
    eo.logging_type = ceres::SILENT;
    ceres::Solver::Summary es;
    ceres::Solve(eo, &pp, &es);
    const cv::Point2d got(c[0], c[1]);
    if (cv::pointPolygonTest(eye, cv::Point2f(got), false) < 0 || cv::norm(got - home) > 0.12 * iod)
      c = {home.x, home.y};
  }
  return cv::Point2f(float(c[0]), float(c[1]));
}

// 6. Quality and pose, and the warnings a photo that is not frontal or not neutral gets.
void assess_fit(FaceModel& m) {
  double ss = 0;
  for (const MeshVertex& v : m.mesh.vertices)
    if (v.landmark >= 0) {
      const cv::Point2f d = v.p - m.landmarks[v.landmark];
      ss += d.dot(d);
    }
  auto L = [&](int i) { return cv::Point2d(m.landmarks[i]); };
  auto mean_of = [&](int a, int b) {
    cv::Point2d s;
    for (int i = a; i <= b; ++i) s += L(i);
    return s / double(b - a + 1);
  };
  const cv::Point2d er = mean_of(36, 41), el = mean_of(42, 47), axis = el - er;
  m.fit.iod_px = cv::norm(axis);
  m.fit.rms_landmark_px = std::sqrt(ss / kNumLandmarks);
  m.fit.rms_landmark_iod = m.fit.rms_landmark_px / m.fit.iod_px;
  m.fit.roll_deg = std::atan2(axis.y, axis.x) * 180 / M_PI;
  const cv::Point2d ux = axis / m.fit.iod_px;
  const double dr = (L(30) - L(0)).dot(ux), dl = (L(16) - L(30)).dot(ux);
  m.fit.yaw_deg = std::asin(std::clamp((dl - dr) / (dl + dr), -1.0, 1.0)) * 180 / M_PI;
  char buf[160];
  auto warn = [&](const char* fmt, double v) {
    std::snprintf(buf, sizeof buf, fmt, v);
    m.fit.warnings.push_back(buf);
  };
  if (std::abs(m.fit.roll_deg) > 8) warn("the head is tilted (roll %.0f degrees): the photo should be frontal", m.fit.roll_deg);
  if (std::abs(m.fit.yaw_deg) > 12) warn("the head is turned (yaw about %.0f degrees): the photo should be frontal", m.fit.yaw_deg);
  const double gap = cv::norm(L(66) - L(62)) / m.fit.iod_px;
  if (gap > 0.08) warn("the mouth is open (lip gap %.2f IOD): the photo should be neutral", gap);
  for (int e : {36, 42}) {
    const double ear = (cv::norm(L(e + 1) - L(e + 5)) + cv::norm(L(e + 2) - L(e + 4))) / (2 * cv::norm(L(e + 3) - L(e)));
    if (ear < 0.15) {
      warn("an eye looks closed (opening %.2f of its width): the photo should be neutral", ear);
      break;
    }
  }
  const double mw = cv::norm(L(54) - L(48)) / m.fit.iod_px;
  if (mw > 1.05) warn("the mouth is wide (%.2f IOD, smiling?): the photo should be neutral", mw);
}

}  // namespace

FaceModel fit_face(const cv::Mat& bgr, const Photo& photo, const LandmarkDetector& detector, const FitOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string name = photo.path.string();
  if (bgr.empty() || bgr.type() != CV_8UC3) throw FitError(name + ": expected an 8-bit colour image");
  if (std::min(bgr.cols, bgr.rows) < 48)
    throw FitError(name + ": the image is too small (" + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) +
                   "); a face needs at least about 80x80 pixels");
  const MeshTemplate& tm = mesh_template();

  const std::vector<DetectedFace> faces = detector.detect(bgr);
  const size_t pick = pick_face(faces, name, opt);
  FaceModel m;
  m.photo = photo;
  m.photo.width = bgr.cols, m.photo.height = bgr.rows;
  m.face_box = faces[pick].box;
  m.landmarks = opt.stable_landmarks ? detector.stable_landmarks(bgr, m.face_box)
                                     : detector.landmarks(bgr, m.face_box);

  Placement placement = place_template(tm, m.landmarks);
  const std::unique_ptr<ImageTerms> image = image_terms(bgr, m.face_box, placement.iod);
  refine(tm, *image, opt, placement, m.fit);
  bool clamped = false;
  const std::vector<cv::Point2f> pos = build_mesh(tm, placement, bgr.size(), m, clamped);

  for (const auto& [fp, first] : {std::pair<const char*, int>{"3.5", 42}, {"3.6", 36}})
    m.feature_points[fp] = find_pupil(tm, pos, first, *image, placement.iod, opt.refine);
  for (const MeshVertex& v : m.mesh.vertices)
    if (v.role == VertexRole::Feature) m.feature_points[v.fp] = v.p;
  try {
    m.fapu = fap::compute_fapu(m.face_frame_points());
  } catch (const std::invalid_argument& e) {
    throw FitError(name + ": the fitted face is implausible: " + e.what());
  }

  assess_fit(m);
  if (clamped) m.fit.warnings.push_back("the face reaches the image border: the forehead or outline was cut at the edge");
  m.fit.seconds = seconds_since(t0);
  return m;
}

FaceModel fit_photo(const std::filesystem::path& path, const LandmarkDetector& detector, const FitOptions& options) {
  cv::Mat bgr = read_image_bgr8(path);
  Photo p;
  std::error_code ec;
  p.path = std::filesystem::absolute(path, ec);
  if (ec) p.path = path;
  p.hash = hash_file(path);
  FaceModel m = fit_face(bgr, p, detector, options);
  m.photo.path = p.path;
  return m;
}

cv::Mat draw_fit_overlay(const cv::Mat& bgr, const FaceModel& m) {
  cv::Mat out = bgr.clone();
  const double s = std::max(1.0, m.fit.iod_px / 100);  // line widths follow the face size
  const int thin = 1, thick = std::max(1, int(std::lround(2 * s)));
  const auto& V = m.mesh.vertices;
  for (const Triangle& t : m.mesh.triangles)
    for (int k = 0; k < 3; ++k)
      cv::line(out, V[t.v[k]].p, V[t.v[(k + 1) % 3]].p,
               t.region == Region::Background ? cv::Scalar(150, 150, 150) : cv::Scalar(80, 200, 80), thin, cv::LINE_AA);
  for (int c = 0; c < kNumCurves; ++c) {
    auto it = m.mesh.curves.find(kCurves[size_t(c)].name);
    if (it == m.mesh.curves.end()) continue;
    std::vector<cv::Point> poly;
    for (int i : it->second) poly.emplace_back(cv::Point(V[i].p * 16));
    cv::polylines(out, poly, true, curve_colour(c), thick, cv::LINE_AA, 4);
  }
  const double fs = 0.28 * s;
  for (const auto& [id, p] : m.feature_points) {
    cv::circle(out, cv::Point(p * 16), int(2 * s * 16), {0, 0, 255}, cv::FILLED, cv::LINE_AA, 4);
    cv::putText(out, id, p + cv::Point2f(float(3 * s), float(-2 * s)), cv::FONT_HERSHEY_SIMPLEX, fs, {0, 0, 0},
                std::max(2, int(2 * s)), cv::LINE_AA);
    cv::putText(out, id, p + cv::Point2f(float(3 * s), float(-2 * s)), cv::FONT_HERSHEY_SIMPLEX, fs, {255, 255, 255},
                1, cv::LINE_AA);
  }
  return out;
}

}  // namespace feri::render
