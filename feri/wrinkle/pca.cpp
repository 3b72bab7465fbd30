#include "feri/wrinkle/pca.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace feri {

Pca fit_pca(const Eigen::MatrixXf& data, const PcaOptions& o) {
  const Eigen::Index d = data.rows(), n = data.cols();
  if (n < 2 || d < 1) throw std::invalid_argument("PCA needs at least 2 samples");
  Pca p;
  p.mean = data.rowwise().mean();
  const Eigen::MatrixXf x = data.colwise() - p.mean;
  // Gram matrix (n x n), in double for the eigen decomposition.
  Eigen::MatrixXf g(n, n);
  g.setZero();
  g.selfadjointView<Eigen::Lower>().rankUpdate(x.transpose());
  const Eigen::MatrixXd gd = g.selfadjointView<Eigen::Lower>().toDenseMatrix().cast<double>();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(gd);
  const Eigen::VectorXd ev = es.eigenvalues().reverse().cwiseMax(0.0);  // decreasing
  const Eigen::MatrixXd evec = es.eigenvectors().rowwise().reverse();
  const double denom = double(n - 1);
  p.total_variance = ev.sum() / denom;
  const Eigen::Index avail = std::min<Eigen::Index>(n - 1, d);
  Eigen::Index k = std::min<Eigen::Index>(std::max(1, o.components), avail);
  if (o.variance > 0) {
    double acc = 0;
    k = avail;
    for (Eigen::Index i = 0; i < avail; ++i) {
      acc += ev(i) / denom;
      if (acc >= o.variance * p.total_variance) {
        k = i + 1;
        break;
      }
    }
  }
  // Drop components without variance (a degenerate data set).
  while (k > 1 && ev(k - 1) <= 1e-12 * std::max(1.0, ev(0))) --k;
  p.basis.resize(d, k);
  p.variances.resize(k);
  for (Eigen::Index i = 0; i < k; ++i) {
    const double l = ev(i);
    Eigen::VectorXf u = x * evec.col(i).cast<float>();
    const float nrm = u.norm();
    if (nrm > 0) u /= nrm;
    p.basis.col(i) = u;
    p.variances(i) = float(l / denom);
  }
  return p;
}

double reconstruction_rmse(const Pca& p, const Eigen::MatrixXf& data, int k) {
  const int kk = (k <= 0 || k > p.components()) ? p.components() : k;
  const auto b = p.basis.leftCols(kk);
  const Eigen::MatrixXf x = data.colwise() - p.mean;
  const Eigen::MatrixXf c = b.transpose() * x;
  const Eigen::MatrixXf r = x - b * c;
  return std::sqrt(double(r.squaredNorm()) / double(std::max<Eigen::Index>(1, r.size())));
}

}  // namespace feri
