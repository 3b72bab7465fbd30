#include "feri/track/landmark_map.h"

#include <stdexcept>

#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri {
namespace {

// The rows generated from spec/landmark-feature-points.tsv.
struct Row {
  const char* id;
  const char* landmarks;
  const char* description;
};
const Row kRows[] = {
#include "landmark_feature_points.inc"
};

std::vector<LandmarkFeaturePoint> parse_map() {
  std::vector<LandmarkFeaturePoint> out;
  for (const Row& r : kRows) {
    LandmarkFeaturePoint p{r.id, {}, r.description};
    std::string s = r.landmarks;
    size_t start = 0;
    while (start <= s.size()) {
      size_t end = s.find(',', start);
      if (end == std::string::npos) end = s.size();
      int v = std::stoi(s.substr(start, end - start));
      if (v < 0 || v >= render::kNumLandmarks) throw std::logic_error("landmark-feature-points.tsv: bad index " + s);
      p.landmarks.push_back(v);
      start = end + 1;
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace

const std::vector<LandmarkFeaturePoint>& landmark_feature_points() {
  static const std::vector<LandmarkFeaturePoint> m = parse_map();
  return m;
}

fap::FeaturePoints feature_points_from_landmarks(std::span<const cv::Point2f> lm) {
  if (lm.size() != size_t(render::kNumLandmarks)) throw std::invalid_argument("expected 68 landmarks");
  fap::FeaturePoints fp;
  for (const LandmarkFeaturePoint& p : landmark_feature_points()) {
    cv::Point2f s(0, 0);
    for (int i : p.landmarks) s += lm[i];
    s *= 1.0f / float(p.landmarks.size());
    fp[p.id] = render::image_to_face(s);
  }
  return fp;
}

}  // namespace feri
