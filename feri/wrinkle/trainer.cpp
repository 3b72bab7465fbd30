#include "feri/wrinkle/trainer.h"

#include <chrono>
#include <cmath>
#include <ctime>
#include <stdexcept>
#include <string>

namespace feri {
namespace {

std::string now_iso() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}


}  // namespace

WrinkleTrainer::WrinkleTrainer(const cv::Mat& ref_bgr, const CurvePoints& ref_curves, const render::Mesh& ref_mesh,
                               const TrainOptions& o)
    : opt_(o), ex_(ref_bgr, ref_curves, [&] {
        std::vector<cv::Point2f> v;
        for (const auto& mv : ref_mesh.vertices) v.push_back(mv.p);
        return v;
      }(), [&] {
        std::vector<render::Tri> t;
        for (const auto& tr : ref_mesh.triangles) t.push_back(tr.v);
        return t;
      }(), o.ratio) {
  for (const auto& tr : ref_mesh.triangles)
    if (tr.region == render::Region::Skin) skin_.push_back(tr.v);
  const cv::Mat& W = ex_.reference_masks().W;
  for (int y = 0; y < W.rows; ++y)
    for (int x = 0; x < W.cols; ++x)
      if (W.at<uchar>(y, x)) pixels_.push_back(y * W.cols + x);
  if (pixels_.empty()) throw std::invalid_argument("wrinkle model: the reference frame's wrinkle region is empty");
  for (int fap : o.ignored_faps)
    if (fap < 1 || fap > kFapDims) throw std::invalid_argument("wrinkle model: no FAP " + std::to_string(fap) + " to leave out");
}

void WrinkleTrainer::add(const cv::Mat& bgr, const cv::Matx23d& to_ref, const CurvePoints& curves,
                         std::span<const cv::Point2f> mesh, const fap::Frame& expanded) {
  auto vec = [&](const cv::Mat& R) {
    Eigen::VectorXf v(Eigen::Index(pixels_.size()));
    const float* r = R.ptr<float>(0);
    for (size_t i = 0; i < pixels_.size(); ++i) v(Eigen::Index(i)) = r[pixels_[i]];
    return v;
  };
  cv::Mat R;
  if (opt_.render_mesh) {
    if (mesh.empty()) throw std::invalid_argument("wrinkle model: a training frame without its render mesh");
    ex_.eri(bgr, to_ref, mesh, R);
  } else {
    ex_.feri(bgr, to_ref, curves, R);
  }
  feri_.push_back(vec(R));
  if (opt_.eri_baseline && !opt_.render_mesh && !mesh.empty()) {
    ex_.eri(bgr, to_ref, mesh, R);
    eri_.push_back(vec(R));
  }
  x_.push_back(fap_vector(expanded));
}

WrinkleModel WrinkleTrainer::finish(const std::function<void(int, int)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const Eigen::Index n = Eigen::Index(feri_.size()), d = Eigen::Index(pixels_.size());
  if (n < 4) throw std::invalid_argument("wrinkle model: need at least 4 training frames, got " + std::to_string(n));
  Eigen::MatrixXf data(d, n);
  for (Eigen::Index j = 0; j < n; ++j) data.col(j) = feri_[size_t(j)];
  WrinkleModel m;
  const Pca pca = fit_pca(data, opt_.pca);
  const int k = pca.components();
  m.info.pca_rmse_feri = reconstruction_rmse(pca, data, k);
  if (eri_.size() == size_t(n)) {
    Eigen::MatrixXf e(d, n);
    for (Eigen::Index j = 0; j < n; ++j) e.col(j) = eri_[size_t(j)];
    PcaOptions po;
    po.components = k;
    const Pca pe = fit_pca(e, po);
    m.info.pca_rmse_eri = reconstruction_rmse(pe, e, k);
  }
  // Targets: the training FERIs' coefficients.
  const Eigen::MatrixXf coeffs = (pca.basis.transpose() * (data.colwise() - pca.mean)).transpose();  // n x k
  m.norm = FapNormaliser::fit(x_);
  for (int fap : opt_.ignored_faps) m.norm.inv_std[size_t(fap - 1)] = 0;  // as for a constant input: not used
  Eigen::MatrixXf X(n, kFapDims);
  for (Eigen::Index j = 0; j < n; ++j) {
    float row[kFapDims];
    m.norm.apply(x_[size_t(j)], row);
    for (int q = 0; q < kFapDims; ++q) X(j, q) = row[q];
  }
  m.svr = train_svr_bank(X, coeffs, opt_.svr, progress);

  m.canonical = opt_.ratio.canonical;
  m.info.alignment = opt_.render_mesh ? "render" : opt_.ratio.align ? "curves" : "none";
  m.mesh = ex_.canonical_mesh();
  m.triangles = skin_;
  m.pixels = pixels_;
  m.mean = pca.mean;
  m.basis = pca.basis;
  m.variances = pca.variances;
  m.info.frames = int(n);
  m.info.components = k;
  m.info.explained = pca.explained();
  double se = 0, sv = 0;
  for (const SvrComponent& c : m.svr.components) {
    se += c.cv_rmse * c.cv_rmse;
    sv += c.y_std * c.y_std;
  }
  m.info.cv_rmse = std::sqrt(se / k);
  m.info.cv_relative = sv > 0 ? std::sqrt(se / sv) : 0;
  m.info.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  m.info.created = now_iso();
  return m;
}

}  // namespace feri
