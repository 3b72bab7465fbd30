#include "feri/wrinkle/svr.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <mutex>
#include <opencv2/core/eigen.hpp>
#include <opencv2/ml.hpp>
#include <stdexcept>
#include <thread>
#include <unordered_map>

namespace feri {

FapVector fap_vector(const fap::Frame& f) {
  FapVector x{};
  for (int n = 3; n <= fap::kNumFaps; ++n) x[size_t(n - 1)] = float(f.value(n));
  return x;
}

FapNormaliser FapNormaliser::fit(const std::vector<FapVector>& xs) {
  FapNormaliser z;
  if (xs.empty()) return z;
  for (int d = 0; d < kFapDims; ++d) {
    double s = 0, s2 = 0;
    for (const FapVector& x : xs) s += x[size_t(d)];
    const double m = s / double(xs.size());
    for (const FapVector& x : xs) s2 += (x[size_t(d)] - m) * (x[size_t(d)] - m);
    const double sd = std::sqrt(s2 / double(xs.size()));
    z.mean[size_t(d)] = float(m);
    z.inv_std[size_t(d)] = sd > 1e-6 ? float(1.0 / sd) : 0.0f;
  }
  return z;
}

void FapNormaliser::apply(const FapVector& x, float* out) const {
  for (int d = 0; d < kFapDims; ++d) out[d] = (x[size_t(d)] - mean[size_t(d)]) * inv_std[size_t(d)];
}

int FapNormaliser::used() const {
  int n = 0;
  for (float v : inv_std) n += v != 0;
  return n;
}

namespace {

cv::Ptr<cv::ml::SVM> fit_cv(const Eigen::MatrixXf& X, const Eigen::VectorXf& y, const SvrParams& p) {
  cv::Mat xs, ys;
  cv::eigen2cv(X, xs);
  cv::eigen2cv(y, ys);
  auto svm = cv::ml::SVM::create();
  svm->setType(cv::ml::SVM::EPS_SVR);
  svm->setKernel(cv::ml::SVM::RBF);
  svm->setC(p.C);
  svm->setGamma(p.gamma);
  svm->setP(p.epsilon);
  svm->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, 100000, 1e-3));
  svm->train(cv::ml::TrainData::create(xs, cv::ml::ROW_SAMPLE, ys));
  return svm;
}

// The support vectors of a trained model as rows of X (exact float match).
void extract(const cv::ml::SVM& svm, const Eigen::MatrixXf& X, SvrComponent& c) {
  cv::Mat alpha, idx;
  c.rho = svm.getDecisionFunction(0, alpha, idx);
  const cv::Mat svs = svm.getSupportVectors();
  std::unordered_map<std::string, int> rows;
  rows.reserve(size_t(X.rows()));
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> xr = X;
  for (Eigen::Index i = 0; i < xr.rows(); ++i)
    rows.emplace(std::string(reinterpret_cast<const char*>(xr.row(i).data()), size_t(xr.cols()) * sizeof(float)), int(i));
  c.sv.clear();
  c.alpha.clear();
  cv::Mat alpha_d;
  alpha.convertTo(alpha_d, CV_64F);
  for (int j = 0; j < int(idx.total()); ++j) {
    const int s = idx.at<int>(j);
    const float* row = svs.ptr<float>(s);
    auto it = rows.find(std::string(reinterpret_cast<const char*>(row), size_t(svs.cols) * sizeof(float)));
    if (it == rows.end()) throw std::runtime_error("SVR: a support vector is not a training vector");
    c.sv.push_back(it->second);
    c.alpha.push_back(float(alpha_d.at<double>(j)));
  }
}

double rbf_sum(const SvrComponent& c, const Eigen::MatrixXf& X, const float* x) {
  double s = -c.rho;
  for (size_t i = 0; i < c.sv.size(); ++i) {
    const auto row = X.row(c.sv[i]);
    double d2 = 0;
    for (Eigen::Index k = 0; k < X.cols(); ++k) {
      const double t = double(row(k)) - x[k];
      d2 += t * t;
    }
    s += c.alpha[i] * std::exp(-c.params.gamma * d2);
  }
  return s;
}

}  // namespace

SvrFit train_svr(const Eigen::MatrixXf& X, const Eigen::VectorXf& y, const SvrParams& p) {
  if (X.rows() != y.size() || X.rows() < 2) throw std::invalid_argument("SVR: need at least 2 samples, one target each");
  SvrFit f;
  f.comp.params = p;
  cv::Ptr<cv::ml::SVM> svm;
  try {
    svm = fit_cv(X, y, p);
  } catch (const cv::Exception& e) {
    // OpenCV refuses a solution without support vectors: every target lies within epsilon of
    // one constant, which is then the whole model (the middle of the targets' range).
    if (e.err.find("sv_count") == std::string::npos) throw std::runtime_error("SVR: " + e.err);
    f.comp.rho = -0.5 * double(y.maxCoeff() + y.minCoeff());
    return f;
  }
  extract(*svm, X, f.comp);
  return f;
}

Eigen::VectorXf SvrFit::predict(const Eigen::MatrixXf& X_train, const Eigen::MatrixXf& test) const {
  Eigen::VectorXf out(test.rows());
  std::vector<float> row(size_t(test.cols()));
  for (Eigen::Index i = 0; i < test.rows(); ++i) {
    for (Eigen::Index k = 0; k < test.cols(); ++k) row[size_t(k)] = test(i, k);
    out(i) = float(rbf_sum(comp, X_train, row.data()));
  }
  return out;
}

Eigen::VectorXf opencv_svr_predict(const Eigen::MatrixXf& X, const Eigen::VectorXf& y, const SvrParams& p,
                                   const Eigen::MatrixXf& test) {
  auto svm = fit_cv(X, y, p);
  cv::Mat t, r;
  cv::eigen2cv(test, t);
  svm->predict(t, r);
  Eigen::VectorXf out(test.rows());
  for (int i = 0; i < r.rows; ++i) out(i) = r.at<float>(i);
  return out;
}

void SvrBank::predict(const float* x, float* out, std::vector<float>& scratch) const {
  const Eigen::Index m = sv.rows();
  // Components trained with the same gamma share one kernel row exp(-gamma d2) over the
  // shared support-vector set (the grid has few gammas), so each distinct gamma costs m
  // exponentials instead of one per (component, support vector) pair. The sums run in the
  // same order as per component, so the result does not change.
  std::vector<double> gammas;
  for (const SvrComponent& comp : components)
    if (std::find(gammas.begin(), gammas.end(), comp.params.gamma) == gammas.end()) gammas.push_back(comp.params.gamma);
  scratch.resize(size_t(m) * (gammas.size() + 1));
  float* d2 = scratch.data();
  for (Eigen::Index j = 0; j < m; ++j) {
    const float* r = sv.row(j).data();
    float s = 0;
    for (int k = 0; k < dims; ++k) {
      const float t = r[k] - x[k];
      s += t * t;
    }
    d2[j] = s;
  }
  for (size_t g = 0; g < gammas.size(); ++g) {
    const float ng = -float(gammas[g]);
    float* kr = d2 + size_t(m) * (g + 1);
    for (Eigen::Index j = 0; j < m; ++j) kr[j] = std::exp(ng * d2[j]);
  }
  for (size_t c = 0; c < components.size(); ++c) {
    const SvrComponent& comp = components[c];
    const size_t g = size_t(std::find(gammas.begin(), gammas.end(), comp.params.gamma) - gammas.begin());
    const float* kr = d2 + size_t(m) * (g + 1);
    float s = 0;
    for (size_t i = 0; i < comp.sv.size(); ++i) s += comp.alpha[i] * kr[comp.sv[i]];
    out[c] = float((double(s) - comp.rho) * comp.y_std + comp.y_mean);
  }
}

SvrPredictor::SvrPredictor(const SvrBank& b) {
  const Eigen::Index m = b.sv.rows();
  for (int d = 0; d < b.dims; ++d)
    (m > 0 && b.sv.col(d).cwiseAbs().maxCoeff() > 0 ? dims_ : unused_dims_).push_back(d);
  sv_.resize(m, Eigen::Index(dims_.size()));
  for (size_t j = 0; j < dims_.size(); ++j) sv_.col(Eigen::Index(j)) = b.sv.col(dims_[j]);
  for (size_t c = 0; c < b.components.size(); ++c) {
    const SvrComponent& comp = b.components[c];
    auto g = std::find_if(groups_.begin(), groups_.end(), [&](const Group& q) { return q.neg_gamma == -float(comp.params.gamma); });
    if (g == groups_.end()) g = groups_.insert(groups_.end(), Group{-float(comp.params.gamma), {}, {}});
    g->components.push_back(int(c));
    rho_.push_back(comp.rho);
    y_std_.push_back(comp.y_std);
    y_mean_.push_back(comp.y_mean);
  }
  for (Group& g : groups_) {
    g.alpha = Eigen::MatrixXf::Zero(m, Eigen::Index(g.components.size()));
    for (size_t j = 0; j < g.components.size(); ++j) {
      const SvrComponent& comp = b.components[size_t(g.components[j])];
      for (size_t i = 0; i < comp.sv.size(); ++i) g.alpha(comp.sv[i], Eigen::Index(j)) += comp.alpha[i];
    }
  }
  d2_.resize(m);
  k_.resize(m);
}

void SvrPredictor::predict(const float* x, float* out) {
  // Dimensions no support vector uses add the same x^2 to every distance (0 in practice:
  // they are the inputs that did not vary in training, standardised to 0).
  float rest = 0;
  for (int d : unused_dims_) rest += x[d] * x[d];
  d2_.setConstant(rest);
  for (size_t j = 0; j < dims_.size(); ++j) d2_.array() += (sv_.col(Eigen::Index(j)).array() - x[dims_[j]]).square();
  for (Group& g : groups_) {
    for (Eigen::Index i = 0; i < k_.size(); ++i) k_(i) = std::exp(g.neg_gamma * d2_(i));
    sums_.noalias() = g.alpha.transpose() * k_;
    for (size_t j = 0; j < g.components.size(); ++j) {
      const size_t c = size_t(g.components[j]);
      out[c] = float((double(sums_(Eigen::Index(j))) - rho_[c]) * y_std_[c] + y_mean_[c]);
    }
  }
}

SvrBank train_svr_bank(const Eigen::MatrixXf& X, const Eigen::MatrixXf& Y, const SvrSearch& search,
                       const std::function<void(int, int)>& progress) {
  const Eigen::Index n = X.rows(), k = Y.cols();
  if (n < 4 || Y.rows() != n) throw std::invalid_argument("SVR: need at least 4 frames with targets");
  int used = 0;
  for (Eigen::Index d = 0; d < X.cols(); ++d) used += X.col(d).cwiseAbs().maxCoeff() > 0;
  used = std::max(used, 1);
  const int folds = std::clamp(search.folds, 2, int(n));
  std::vector<SvrComponent> comps(static_cast<size_t>(k));
  std::atomic<int> next{0}, done{0};
  std::mutex mu;
  std::exception_ptr failure;  // the first worker's exception, rethrown after every join
  auto work_on = [&](int c) {
    SvrComponent& comp = comps[size_t(c)];
    const Eigen::VectorXf y = Y.col(c);
    comp.y_mean = y.mean();
    comp.y_std = std::sqrt(double((y.array() - float(comp.y_mean)).square().mean()));
    if (comp.y_std <= 1e-12) comp.y_std = 1;
    const Eigen::VectorXf ys = ((y.array() - float(comp.y_mean)) / float(comp.y_std)).matrix();
    double best = std::numeric_limits<double>::infinity();
    SvrParams bp;
    for (double C : search.C)
      for (double g : search.gamma_scaled)
        for (double e : search.epsilon) {
          const SvrParams p{C, g / used, e};
          double se = 0;
          for (int f = 0; f < folds; ++f) {
            const Eigen::Index a = n * f / folds, b = n * (f + 1) / folds;
            Eigen::MatrixXf xt(n - (b - a), X.cols()), xv = X.middleRows(a, b - a);
            Eigen::VectorXf yt(n - (b - a));
            xt << X.topRows(a), X.bottomRows(n - b);
            yt << ys.head(a), ys.tail(n - b);
            const SvrFit fit = train_svr(xt, yt, p);
            se += double((fit.predict(xt, xv) - ys.segment(a, b - a)).squaredNorm());
          }
          const double rmse = std::sqrt(se / double(n));
          if (rmse < best) {
            best = rmse;
            bp = p;
          }
        }
    SvrFit fit = train_svr(X, ys, bp);
    const double tr = std::sqrt(double((fit.predict(X, X) - ys).squaredNorm()) / double(n));
    fit.comp.y_mean = comp.y_mean;
    fit.comp.y_std = comp.y_std;
    fit.comp.cv_rmse = best * comp.y_std;
    fit.comp.train_rmse = tr * comp.y_std;
    comp = fit.comp;
    const int d = ++done;
    if (progress) {
      std::lock_guard lock(mu);
      progress(d, int(k));
    }
  };
  auto work = [&] {
    for (int c; (c = next++) < k;) {
      try {
        work_on(c);
      } catch (...) {
        std::lock_guard lock(mu);
        if (!failure) failure = std::current_exception();
        next = int(k);
      }
    }
  };
  const int nt = std::max(1, std::min<int>(int(k), search.threads > 0 ? search.threads : int(std::thread::hardware_concurrency())));
  std::vector<std::thread> pool;
  for (int t = 1; t < nt; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);

  // One shared support-vector set: the union of every component's training rows.
  SvrBank bank;
  bank.dims = int(X.cols());
  std::vector<int> remap(size_t(n), -1);
  std::vector<int> rows;
  for (const SvrComponent& c : comps)
    for (int i : c.sv)
      if (remap[size_t(i)] < 0) {
        remap[size_t(i)] = int(rows.size());
        rows.push_back(i);
      }
  bank.sv.resize(Eigen::Index(rows.size()), X.cols());
  for (size_t j = 0; j < rows.size(); ++j) bank.sv.row(Eigen::Index(j)) = X.row(rows[j]);
  for (SvrComponent& c : comps)
    for (int& i : c.sv) i = remap[size_t(i)];
  bank.components = std::move(comps);
  return bank;
}

}  // namespace feri
