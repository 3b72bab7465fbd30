#include "feri/wrinkle/evaluate.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace feri {

double correlation(const Eigen::VectorXf& a, const Eigen::VectorXf& b) {
  const Eigen::ArrayXd x = a.cast<double>().array() - a.cast<double>().mean();
  const Eigen::ArrayXd y = b.cast<double>().array() - b.cast<double>().mean();
  const double d = std::sqrt((x * x).sum() * (y * y).sum());
  return d > 0 ? (x * y).sum() / d : 0.0;
}

double masked_ssim(const cv::Mat& a8, const cv::Mat& b8, const cv::Mat& mask) {
  cv::Mat a, b;
  a8.convertTo(a, CV_32F);
  b8.convertTo(b, CV_32F);
  const double c1 = 6.5025, c2 = 58.5225;
  cv::Mat ma, mb, saa, sbb, sab;
  const cv::Size k(11, 11);
  cv::GaussianBlur(a, ma, k, 1.5);
  cv::GaussianBlur(b, mb, k, 1.5);
  cv::GaussianBlur(a.mul(a), saa, k, 1.5);
  cv::GaussianBlur(b.mul(b), sbb, k, 1.5);
  cv::GaussianBlur(a.mul(b), sab, k, 1.5);
  saa -= ma.mul(ma);
  sbb -= mb.mul(mb);
  sab -= ma.mul(mb);
  cv::Mat num = (2 * ma.mul(mb) + c1).mul(2 * sab + c2);
  cv::Mat den = (ma.mul(ma) + mb.mul(mb) + c1).mul(saa + sbb + c2);
  cv::Mat s;
  cv::divide(num, den, s);
  return cv::mean(s, mask)[0];
}

double masked_psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  const int n = cv::countNonZero(mask);
  if (n == 0) return 0;
  const double l2 = cv::norm(a, b, cv::NORM_L2SQR, mask);
  const double mse = l2 / n;
  return mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99.0;
}

}  // namespace feri
