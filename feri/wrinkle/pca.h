// Principal component analysis of ratio images ("Eigen FERI"), with Eigen.
//
// Samples are columns of a d x n matrix (d pixels, n frames). With n much smaller than d the
// eigenvectors come from the n x n Gram matrix of the centred samples (the snapshot method),
// so 950 frames of 20 000 pixels take a second or two.
#pragma once

#include <Eigen/Dense>

namespace feri {

struct PcaOptions {
  int components = 23;    // used when variance <= 0
  double variance = 0;    // > 0: the fewest components explaining at least this fraction
};

struct Pca {
  Eigen::VectorXf mean;        // d
  Eigen::MatrixXf basis;       // d x k, orthonormal columns, by decreasing variance
  Eigen::VectorXf variances;   // k: the variance along each component
  double total_variance = 0;   // sum of all eigenvalues (per sample)
  double explained() const { return total_variance > 0 ? double(variances.sum()) / total_variance : 1.0; }
  int components() const { return int(basis.cols()); }

  Eigen::VectorXf project(const Eigen::Ref<const Eigen::VectorXf>& x) const { return basis.transpose() * (x - mean); }
  Eigen::VectorXf reconstruct(const Eigen::Ref<const Eigen::VectorXf>& c) const { return mean + basis * c; }
};

// data: d x n, one sample per column. Throws std::invalid_argument for fewer than 2 samples.
Pca fit_pca(const Eigen::MatrixXf& data, const PcaOptions& options = {});
// RMS over every entry of (data - reconstruct(project(data))) using the first k components
// (k <= 0 or more than available: all of them).
double reconstruction_rmse(const Pca& pca, const Eigen::MatrixXf& data, int k = 0);

}  // namespace feri
