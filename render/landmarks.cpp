#include "render/landmarks.h"

#include <algorithm>
#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "render/data.h"

namespace feri::render {

struct LandmarkDetector::Impl {
  // dlib's detector keeps scratch buffers: not const-callable, hence mutable.
  mutable dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  dlib::shape_predictor predictor;
};

LandmarkDetector::LandmarkDetector(const std::filesystem::path& predictor) : impl_(std::make_unique<Impl>()) {
  const std::filesystem::path p = predictor.empty() ? data::require(data::Item::DlibLandmarks) : predictor;
  try {
    dlib::deserialize(p.string()) >> impl_->predictor;
  } catch (const std::exception& e) {
    throw std::runtime_error(p.string() + ": cannot load dlib's shape predictor: " + e.what());
  }
  if (impl_->predictor.num_parts() != 68)
    throw std::runtime_error(p.string() + ": expected a 68-landmark shape predictor, found " +
                             std::to_string(impl_->predictor.num_parts()) + " parts");
}

LandmarkDetector::~LandmarkDetector() = default;
LandmarkDetector::LandmarkDetector(LandmarkDetector&&) noexcept = default;
LandmarkDetector& LandmarkDetector::operator=(LandmarkDetector&&) noexcept = default;

std::vector<DetectedFace> LandmarkDetector::detect(const cv::Mat& bgr) const {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  dlib::cv_image<unsigned char> view(grey);
  // HOG's window is 80 px. Search at full size first (about 25 ms for 512x600); only when
  // nothing is found in a smallish photo, search again upsampled (four times the pixels).
  std::vector<dlib::rect_detection> dets;
  double scale = 1;
  impl_->detector(view, dets);
  if (dets.empty() && int64_t(grey.cols) * grey.rows < 1000 * 1000) {
    dlib::array2d<unsigned char> big;
    dlib::pyramid_up(view, big, dlib::pyramid_down<2>());
    impl_->detector(big, dets);
    scale = 0.5;
  }
  std::vector<DetectedFace> out;
  for (const auto& d : dets) {
    const dlib::rectangle& r = d.rect;
    cv::Rect box(int(std::lround(r.left() * scale)), int(std::lround(r.top() * scale)),
                 int(std::lround(r.width() * scale)), int(std::lround(r.height() * scale)));
    out.push_back({box, d.detection_confidence});
  }
  std::stable_sort(out.begin(), out.end(), [](const DetectedFace& a, const DetectedFace& b) {
    return a.box.area() > b.box.area();
  });
  return out;
}

std::vector<cv::Point2f> LandmarkDetector::landmarks(const cv::Mat& bgr, const cv::Rect& box) const {
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  dlib::cv_image<unsigned char> view(grey);
  auto predict = [&](const dlib::drectangle& r) {
    dlib::full_object_detection s = impl_->predictor(view, r);
    std::vector<cv::Point2f> pts;
    for (unsigned i = 0; i < s.num_parts(); ++i) pts.emplace_back(float(s.part(i).x()), float(s.part(i).y()));
    return pts;
  };
  return predict(dlib::drectangle(box.x, box.y, box.x + box.width - 1, box.y + box.height - 1));
}

}  // namespace feri::render
