// The landmark to feature point map (spec/landmark-feature-points.tsv, compiled in): which
// of dlib's 68 landmarks make each MPEG-4 feature point the tracker observes.
#pragma once

#include <opencv2/core.hpp>
#include <span>
#include <string>
#include <vector>

#include "fap/fap.h"

namespace feri {

struct LandmarkFeaturePoint {
  std::string id;              // "2.1"
  std::vector<int> landmarks;  // iBUG indices; the point is their mean
  std::string description;
};
const std::vector<LandmarkFeaturePoint>& landmark_feature_points();

// The feature points of 68 landmarks (image pixels) in the MPEG-4 face frame.
fap::FeaturePoints feature_points_from_landmarks(std::span<const cv::Point2f> landmarks);

}  // namespace feri
