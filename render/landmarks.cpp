#include "render/landmarks.h"

#include <algorithm>
#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/image_transforms.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "render/data_paths.h"
#include "render/mesh_template.h"
#include "render/similarity.h"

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
  // HOG's window is 80 px. Search at full size first, the cheap search; only when nothing
  // is found in a smallish photo, search again upsampled (four times the pixels).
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

namespace {

// The canonical frame: the template's landmarks (unit inter-ocular distance) at kScale
// pixels per IOD, and the predictor's box where HOG puts it on frontal faces (a square of
// kBoxSide IODs, centred kBoxCentreY IODs below the eyes), so the predictor sees the box it
// was trained on.
constexpr double kScale = 150;        // above photo IODs of ~90 px, so rounding costs less
constexpr double kBoxSide = 2.63, kBoxCentreY = 0.6;
// The final pass averages the predictor over boxes shifted by up to kJitter IOD and
// scaled by 1 +- kJitterScale (3 x 3 x 3 = 27 runs): each run's answer jumps by
// pixels with tiny changes of the box (its trees' thresholds), their mean does not.
constexpr double kJitter = 0.05, kJitterScale = 0.05;
constexpr int kRecentre = 2;          // single-box passes before it

}  // namespace

cv::Rect face_box(std::span<const cv::Point2f> l) {
  if (l.size() != size_t(kNumLandmarks)) throw std::invalid_argument("face_box: expected the 68 landmarks");
  cv::Point2f right, left;  // the eyes' centres (iBUG 36-41 and 42-47)
  for (int i = 0; i < 6; ++i) right += l[size_t(36 + i)] / 6.0f, left += l[size_t(42 + i)] / 6.0f;
  const cv::Point2f across = left - right, down(-across.y, across.x);
  const double side = kBoxSide * std::hypot(double(across.x), double(across.y));
  const cv::Point2f centre = (right + left) * 0.5f + float(kBoxCentreY) * down;
  const long x = std::lround(centre.x - side / 2), y = std::lround(centre.y - side / 2), s = std::lround(side);
  return {int(x), int(y), int(s), int(s)};
}

std::vector<cv::Point2f> LandmarkDetector::stable_landmarks(const cv::Mat& bgr, const cv::Rect& box) const {
  std::vector<cv::Point2f> L = landmarks(bgr, box);
  const MeshTemplate& tm = mesh_template();
  const int side = int(std::lround(kScale * kBoxSide)), W = 2 * side;  // a box's width of context around it
  const cv::Point2d centre(W / 2.0, W / 2.0);
  std::vector<cv::Point2d> ref(kNumLandmarks);
  for (const TemplateVertex& v : tm.vertices)
    if (v.landmark >= 0) ref[v.landmark] = (v.p - cv::Point2d(0, kBoxCentreY)) * kScale + centre;
  auto box_at = [&](double dx, double dy, double scale) {
    const double sd = std::round(side * scale);
    const long l = std::lround(centre.x + dx - sd / 2), t = std::lround(centre.y + dy - sd / 2);
    return dlib::rectangle(l, t, l + long(sd) - 1, t + long(sd) - 1);
  };
  std::vector<dlib::rectangle> jittered;
  for (double s : {1 - kJitterScale, 1.0, 1 + kJitterScale})
    for (double dx : {-kJitter, 0.0, kJitter})
      for (double dy : {-kJitter, 0.0, kJitter}) jittered.push_back(box_at(dx * kScale, dy * kScale, s));
  const std::vector<dlib::rectangle> single{box_at(0, 0, 1)};

  cv::Mat grey, crop;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  for (int pass = 0; pass <= kRecentre; ++pass) {
    const cv::Matx23d T = fit_similarity(std::vector<cv::Point2d>(L.begin(), L.end()), ref).matrix();
    cv::Matx23d back;
    cv::invertAffineTransform(T, back);
    // Outside the photo reads as black, as it does for dlib on the photo itself.
    cv::warpAffine(grey, crop, T, cv::Size(W, W), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    const dlib::cv_image<unsigned char> view(crop);
    const auto& boxes = pass < kRecentre ? single : jittered;
    std::vector<cv::Point2d> sum(kNumLandmarks);
    for (const dlib::rectangle& r : boxes) {
      const dlib::full_object_detection s = impl_->predictor(view, r);
      for (int i = 0; i < kNumLandmarks; ++i) sum[i] += cv::Point2d(double(s.part(i).x()), double(s.part(i).y()));
    }
    for (int i = 0; i < kNumLandmarks; ++i) {
      const cv::Vec2d p = back * cv::Vec3d(sum[i].x / double(boxes.size()), sum[i].y / double(boxes.size()), 1);
      L[i] = cv::Point2f(float(p[0]), float(p[1]));
    }
  }
  return L;
}

}  // namespace feri::render
