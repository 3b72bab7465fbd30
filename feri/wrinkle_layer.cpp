#include "feri/wrinkle_layer.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace feri {

WrinkleLayer::WrinkleLayer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target,
                           const WrinkleOptions& o)
    : model_(std::move(model)), mesh_(&target.mesh), opt_(o) {
  if (!model_) throw std::invalid_argument("wrinkle layer: no model");
  if (model_->mesh.size() != target.mesh.vertices.size())
    throw std::invalid_argument("wrinkle layer: the model's canonical mesh has " + std::to_string(model_->mesh.size()) +
                                " vertices but the face has " + std::to_string(target.mesh.vertices.size()) +
                                " (a different mesh template)");
  // Only triangles whose canonical footprint touches the FERI pixels can change the frame.
  cv::Mat active = cv::Mat::zeros(model_->canonical, CV_8U);
  for (int p : model_->pixels) active.at<uchar>(p / model_->canonical.width, p % model_->canonical.width) = 255;
  const int grow = int(std::ceil(3 * std::max(0.0, o.sigma))) + 1;
  cv::dilate(active, active, cv::getStructuringElement(cv::MORPH_RECT, {2 * grow + 1, 2 * grow + 1}));
  const std::vector<cv::Point2f>& m = model_->mesh;
  for (const render::Tri& t : model_->triangles) {
    bool touch = false;
    for_each_mapped_pixel(m, m, std::span<const render::Tri>(&t, 1), cv::Rect({0, 0}, model_->canonical),
                          [&](int x, int y, float, float) { touch = touch || active.at<uchar>(y, x); });
    if (touch) tris_.push_back(t);
  }
  coef_.resize(size_t(model_->components()));
}

void WrinkleLayer::apply(cv::Mat& bgr, const std::vector<cv::Point2f>& deformed, const fap::Frame& f) {
  if (deformed.size() != model_->mesh.size()) throw std::invalid_argument("wrinkle layer: deformed mesh size mismatch");
  if (opt_.mean_only)
    std::fill(coef_.begin(), coef_.end(), 0.0f);
  else
    model_->coefficients(f, coef_.data(), scratch_);
  model_->rebuild(coef_.data(), r_);
  if (opt_.sigma > 0) cv::GaussianBlur(r_, r_, {0, 0}, opt_.sigma, opt_.sigma, cv::BORDER_REPLICATE);
  if (opt_.strength != 1.0f) cv::pow(r_, opt_.strength, r_);

  // The target's wrinkle region on the deformed mesh, inside the outline's box.
  const FeatureCurves curves = mesh_curves(*mesh_, deformed);
  cv::Rect box = cv::boundingRect(curves[0]);
  box.x -= 2;
  box.y -= 2;
  box.width += 4;
  box.height += 4;
  box &= cv::Rect({0, 0}, bgr.size());
  wrinkle_mask(curves, bgr.size(), box, w_);
  const cv::Mat& R = r_;
  for_each_mapped_pixel(deformed, model_->mesh, tris_, box, [&](int x, int y, float u, float v) {
    if (!w_.at<uchar>(y, x)) return;
    const float r = sample_bilinear(R, u, v);
    if (r == 1.0f) return;
    cv::Vec3b& px = bgr.at<cv::Vec3b>(y, x);
    for (int c = 0; c < 3; ++c) px[c] = cv::saturate_cast<uchar>(float(px[c]) * r);
  });
}

render::Layer WrinkleLayer::layer() {
  return [this](cv::Mat& bgr, const std::vector<cv::Point2f>& d, const fap::Frame& f) { apply(bgr, d, f); };
}

render::Layer make_wrinkle_layer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target,
                                 const WrinkleOptions& o) {
  auto l = std::make_shared<WrinkleLayer>(std::move(model), target, o);
  return [l](cv::Mat& bgr, const std::vector<cv::Point2f>& d, const fap::Frame& f) { l->apply(bgr, d, f); };
}

}  // namespace feri

namespace feri {
std::shared_ptr<const WrinkleModel> wrinkle_model_option(const std::string& name,
                                                         const std::function<const render::LandmarkDetector&()>& detector) {
  if (name == "default") return default_wrinkle_model(detector());
  return std::make_shared<const WrinkleModel>(load_model(name));
}
}  // namespace feri
