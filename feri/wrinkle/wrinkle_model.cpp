#include "feri/wrinkle/wrinkle_model.h"

namespace feri {

void WrinkleModel::coefficients(const fap::Frame& expanded, float* out, std::vector<float>& scratch) const {
  float x[kFapDims];
  norm.apply(fap_vector(expanded), x);
  svr.predict(x, out, scratch);
}

void WrinkleModel::rebuild(const float* c, cv::Mat& R) const {
  R.create(canonical, CV_32F);
  R.setTo(1.0f);
  const Eigen::Map<const Eigen::VectorXf> cv(c, components());
  const Eigen::VectorXf v = mean + basis * cv;
  float* r = R.ptr<float>(0);
  for (size_t i = 0; i < pixels.size(); ++i) r[pixels[i]] = v(Eigen::Index(i));
}

cv::Mat WrinkleModel::predict_ratio(const fap::Frame& expanded) const {
  std::vector<float> c(static_cast<size_t>(components())), scratch;
  coefficients(expanded, c.data(), scratch);
  cv::Mat R;
  rebuild(c.data(), R);
  return R;
}

Eigen::VectorXf WrinkleModel::vectorise(const cv::Mat& R) const {
  Eigen::VectorXf v(Eigen::Index(pixels.size()));
  const float* r = R.ptr<float>(0);
  for (size_t i = 0; i < pixels.size(); ++i) v(Eigen::Index(i)) = r[pixels[i]];
  return v;
}

}  // namespace feri
