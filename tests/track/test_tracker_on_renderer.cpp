// The tracker's half of the closed loop on its own: the default face rendered in process
// (render::Animation) with one lid or brow FAP moving, tracked frame by frame (feri::Tracker,
// unsmoothed), and each landmark the FAP's feature point is read from compared with the
// renderer's own vertex for that landmark (render::Deformer). The slope of the tracked
// displacement against the vertex's is what the picture and the flow keep of the mesh's
// motion; the encoder's half is ClosedLoop.RendererLandmarksEncodeBack. Skips when dlib's
// model is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/track/landmark_map.h"
#include "feri/track/tracker.h"
#include "render/animation.h"
#include "render/data_paths.h"
#include "render/deform.h"
#include "tests/track/track_test_util.h"

using namespace track_test;

namespace {

double slope(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = double(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double ab = 0, aa = 0;
  for (size_t i = 0; i < a.size(); ++i) ab += (a[i] - ma) * (b[i] - mb), aa += (a[i] - ma) * (a[i] - ma);
  return aa > 0 ? ab / aa : NAN;
}

// One FAP, its amplitude in its own units, and the least slope each of its landmarks keeps
// (a little under what is reached).
struct Want {
  int fap;
  double amplitude;
  double min_slope;
};

}  // namespace

TEST(TrackerOnRenderer, LidsAndBrowsFollowTheMesh) {
  if (!feri::data::find(feri::data::Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent";
  const auto [face, vertex] = renderer_face();
  const feri::render::Deformer deformer(face);
  feri::render::Animation animation({face});
  const feri::render::LandmarkDetector detector;
  // Shortfalls, guarded here: the lids' windows sit on the lid (lid_windows.h), whose skin
  // there the spline moves a little less than the lid's edge. The brows' flow averages the
  // brow with skin beside it that the spline moves less.
  const Want wants[] = {{19, 250, 0.75}, {20, 250, 0.75}, {21, 150, 0.7}, {22, 150, 0.7},
                        {31, 150, 0.7},  {33, 150, 0.85}, {35, 150, 0.8}, {37, 80, 0.75}};
  for (const Want& w : wants) {
    const fap::FapInfo& info = fap::fap_info(w.fap);
    feri::TrackOptions options;
    options.smooth = false;
    options.pose_tolerance = feri::kRenderPoseTolerance;
    feri::Tracker tracker(detector, {25, 1}, options);
    std::vector<std::vector<cv::Point2f>> mesh, tracked;
    // 2 s at 25 fps, one period at 0.5 Hz after a ramp over the first 10 frames from neutral.
    for (int i = 0; i < 50; ++i) {
      fap::Frame f;
      for (int k = 3; k <= fap::kNumFaps; ++k) f.set(k, 0);
      f.set(w.fap, std::round(std::min(1.0, i / 10.0) * w.amplitude * std::sin(2 * M_PI * 0.5 * i / 25.0)));
      const std::vector<cv::Point2f> deformed = deformer.deform(f);
      std::vector<cv::Point2f> lm;
      for (int v : vertex) lm.push_back(deformed[size_t(v)]);
      mesh.push_back(lm);
      const feri::TrackedFrame t = tracker.step(animation.render(f));
      ASSERT_TRUE(t.found) << "FAP " << w.fap << " frame " << i;
      tracked.push_back(t.unsmoothed);
    }
    for (const feri::LandmarkFeaturePoint& p : feri::landmark_feature_points()) {
      if (p.id != std::string(info.feature_point)) continue;
      for (int l : p.landmarks) {
        std::vector<double> a, b;
        for (size_t n = 0; n < mesh.size(); ++n) {
          const cv::Point2f dm = mesh[n][size_t(l)] - mesh[0][size_t(l)], dt = tracked[n][size_t(l)] - tracked[0][size_t(l)];
          a.push_back(info.axis == fap::Axis::X ? dm.x : dm.y);
          b.push_back(info.axis == fap::Axis::X ? dt.x : dt.y);
        }
        const double s = slope(a, b);
        std::printf("tracker on renderer: FAP %d (%s), landmark %d: slope %.2f of the mesh's motion\n", w.fap, info.name, l, s);
        EXPECT_GE(s, w.min_slope) << "FAP " << w.fap << " " << info.name << ", landmark " << l;
        EXPECT_LE(s, 1.25) << "FAP " << w.fap << " " << info.name << ", landmark " << l;
      }
    }
  }
}
