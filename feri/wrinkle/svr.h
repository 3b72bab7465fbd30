// Support vector regression from the 68-dimensional FAP vector to the Eigen FERI
// coefficients: one epsilon-SVR with an RBF kernel per component (OpenCV ml, cv::ml::SVM
// EPS_SVR), inputs standardised, each target standardised by its own mean and deviation,
// C, gamma and epsilon chosen per component by k-fold cross-validation over a grid.
//
// Prediction does not go through cv::ml: every component's support vectors are training
// vectors, so the trained models are kept as one shared support-vector set plus each
// component's (index, alpha) pairs, gamma and rho, and a prediction computes the squared
// distances to the shared set once (SvrBank::predict). The result equals
// cv::ml::SVM::predict (sum_i alpha_i exp(-gamma |x - sv_i|^2) - rho).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <functional>
#include <vector>

#include "fap/fap.h"

namespace feri {

constexpr int kFapDims = fap::kNumFaps;  // 68: element n-1 is FAP n (1 and 2 stay 0)
using FapVector = std::array<float, kFapDims>;

// The low-level FAP values of a resolved frame whose FAP 1/2 were already expanded
// (fap::expand_high_level); elements 0 and 1 (FAP 1, 2) are 0.
FapVector fap_vector(const fap::Frame& expanded);

// Standardisation of the inputs: (x - mean) / std per dimension, 0 for a constant one.
struct FapNormaliser {
  FapVector mean{}, inv_std{};
  static FapNormaliser fit(const std::vector<FapVector>& xs);
  void apply(const FapVector& x, float* out) const;
  int used() const;  // dimensions that vary
};

struct SvrParams {
  double C = 1, gamma = 0.02, epsilon = 0.1;  // epsilon in units of the target's deviation
};

struct SvrSearch {
  // The default grid is small so that 950 frames x 23 components train in well under a
  // minute on two cores; widen it for a finer search.
  std::vector<double> C{1, 10};
  std::vector<double> gamma_scaled{0.5, 2};  // gamma = value / (used input dimensions)
  std::vector<double> epsilon{0.2};
  int folds = 3;    // contiguous blocks (frames of a video are correlated)
  int threads = 0;  // 0: hardware concurrency
};

struct SvrComponent {
  SvrParams params;
  double rho = 0;
  double y_mean = 0, y_std = 1;     // target standardisation
  std::vector<int> sv;              // indices into SvrBank::sv rows
  std::vector<float> alpha;
  double cv_rmse = 0;               // cross-validated RMS error, target units
  double train_rmse = 0;            // on the training data, target units
};

struct SvrBank {
  int dims = kFapDims;
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> sv;  // m x dims (standardised inputs)
  std::vector<SvrComponent> components;

  // x: standardised input (dims). out: one value per component. scratch is resized.
  void predict(const float* x, float* out, std::vector<float>& scratch) const;
};

// A bank prepared for repeated prediction (the render path, once per frame): the support
// vectors by column, so the squared distances vectorise across them; only the input
// dimensions a support vector uses; one kernel row per distinct gamma; and each gamma's
// alphas as a dense (support vectors x components) matrix, so the sums are one matrix-vector
// product. Equals SvrBank::predict up to float summation order. Not thread-safe (scratch).
class SvrPredictor {
 public:
  explicit SvrPredictor(const SvrBank& bank);
  void predict(const float* x, float* out);
  int components() const { return int(rho_.size()); }

 private:
  struct Group {
    float neg_gamma;
    std::vector<int> components;
    Eigen::MatrixXf alpha;  // support vectors x components.size()
  };
  std::vector<int> dims_, unused_dims_;
  Eigen::MatrixXf sv_;  // support vectors x dims_.size(), column-major
  std::vector<Group> groups_;
  std::vector<double> rho_, y_std_, y_mean_;
  Eigen::VectorXf d2_, k_, sums_;
};

// X: n x dims standardised inputs; Y: n x k targets. progress(done, total) per component.
SvrBank train_svr_bank(const Eigen::MatrixXf& X, const Eigen::MatrixXf& Y, const SvrSearch& search = {},
                       const std::function<void(int, int)>& progress = {});

// One SVR with fixed parameters (standardised targets given as is), for tests and the
// cross-validation: returns predictions on `test` rows.
struct SvrFit {
  SvrComponent comp;                 // sv indices are rows of the training X
  Eigen::VectorXf predict(const Eigen::MatrixXf& X_train, const Eigen::MatrixXf& test) const;
};
SvrFit train_svr(const Eigen::MatrixXf& X, const Eigen::VectorXf& y, const SvrParams& p);
// Predictions of a cv::ml::SVM trained the same way, for checking SvrBank against OpenCV.
Eigen::VectorXf opencv_svr_predict(const Eigen::MatrixXf& X, const Eigen::VectorXf& y, const SvrParams& p,
                                   const Eigen::MatrixXf& test);

}  // namespace feri
