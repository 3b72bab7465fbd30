// The tracker's stages on their own: the one-euro filter, the landmark map, the edge curves,
// the head pose, the inner lips and the outer lips' edges. Tests that need dlib's model or
// the default face skip with a message when they are absent.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <bitset>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <span>
#include <string>
#include <tuple>

#include "fap/fap.h"
#include "feri/track/edge_curves.h"
#include "feri/track/encode.h"
#include "feri/track/head_pose.h"
#include "feri/track/inner_lips.h"
#include "feri/track/landmark_map.h"
#include "feri/track/lid_windows.h"
#include "feri/track/neutral_frame.h"
#include "feri/track/output.h"
#include "feri/track/track.h"
#include "render/data_paths.h"
#include "render/default_face.h"
#include "render/deform.h"
#include "render/image_io.h"
#include "render/landmarks.h"
#include "render/mesh_template.h"
#include "render/video.h"
#include "tests/track/track_test_util.h"

namespace fs = std::filesystem;
using feri::data::Item;
using namespace track_test;

// ---------------------------------------------------------------------------------------
// One-euro filter

TEST(OneEuro, FirstSampleAndConstantsPassUnchanged) {
  feri::OneEuroFilter f({1.0, 0.5, 1.0});
  EXPECT_EQ(f(3.5, 0.04), 3.5);
  for (int i = 0; i < 50; ++i) EXPECT_NEAR(f(3.5, 0.04), 3.5, 1e-12);
}

TEST(OneEuro, WithoutBetaIsAFirstOrderLowPass) {
  feri::OneEuroFilter f({2.0, 0.0, 1.0});
  f(0, 0.04);
  const double a = feri::OneEuroFilter::alpha(2.0, 0.04);
  EXPECT_NEAR(a, 1 / (1 + 1 / (2 * M_PI * 2.0 * 0.04)), 1e-12);
  EXPECT_NEAR(f(1, 0.04), a, 1e-12);
  EXPECT_NEAR(f(1, 0.04), a + (1 - a) * a, 1e-12);
}

TEST(OneEuro, SmoothsJitterAndFollowsFastMotionWithLessLag) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1);
  const double dt = 1 / 25.0;
  // Jitter on a still signal: the output's spread is a fraction of the input's.
  feri::OneEuroFilter still({1.0, 0.05, 1.0});
  double in2 = 0, out2 = 0;
  for (int i = 0; i < 500; ++i) {
    double x = noise(rng);
    double y = still(x, dt);
    if (i > 50) in2 += x * x, out2 += y * y;
  }
  EXPECT_LT(std::sqrt(out2 / in2), 0.5);
  // A fast ramp (50 units/s): the adaptive filter lags much less than the plain low-pass.
  feri::OneEuroFilter plain({1.0, 0.0, 1.0}), adaptive({1.0, 0.5, 1.0});
  double lag_plain = 0, lag_adaptive = 0;
  for (int i = 0; i < 50; ++i) {
    double x = 50 * i * dt;
    lag_plain = x - plain(x, dt);
    lag_adaptive = x - adaptive(x, dt);
  }
  EXPECT_GT(lag_plain, 5.0);
  EXPECT_LT(lag_adaptive, 0.3 * lag_plain);
  EXPECT_GT(lag_adaptive, 0.0);
}

// ---------------------------------------------------------------------------------------
// The landmark to feature point map (spec/landmark-feature-points.tsv)

TEST(LandmarkMap, EveryRowIsAKnownFeaturePointWithValidLandmarks) {
  std::set<std::string> known;
  for (const auto& p : fap::feature_point_table()) known.insert(p.id);
  std::set<std::string> seen;
  ASSERT_FALSE(feri::landmark_feature_points().empty());
  for (const auto& p : feri::landmark_feature_points()) {
    EXPECT_TRUE(known.count(p.id)) << p.id << " is not in spec/feature-points.tsv";
    EXPECT_TRUE(seen.insert(p.id).second) << p.id << " is mapped twice";
    ASSERT_FALSE(p.landmarks.empty()) << p.id;
    for (int i : p.landmarks) EXPECT_TRUE(i >= 0 && i < 68) << p.id;
  }
  // Everything the FAPU needs is there.
  for (const char* id : {"3.1", "3.3", "3.5", "3.6", "9.15", "2.2", "8.3", "8.4"}) EXPECT_TRUE(seen.count(id)) << id;
  // The reference correspondence (MPEG4-FA-NOTES): a few anchors.
  auto lm = [&](const std::string& id) {
    for (const auto& p : feri::landmark_feature_points())
      if (p.id == id) return p.landmarks;
    return std::vector<int>{};
  };
  EXPECT_EQ(lm("2.1"), std::vector<int>{8});
  EXPECT_EQ(lm("8.3"), std::vector<int>{54});
  EXPECT_EQ(lm("8.4"), std::vector<int>{48});
  EXPECT_EQ(lm("2.2"), std::vector<int>{62});
  EXPECT_EQ(lm("4.1"), std::vector<int>{22});
  EXPECT_EQ(lm("3.1"), (std::vector<int>{43, 44}));
  EXPECT_EQ(lm("9.15"), std::vector<int>{33});
}

TEST(LandmarkMap, AgreesWithTheFaceMeshTemplate) {
  // The template is spec data of the repository: failing to load it is a failure.
  const feri::render::MeshTemplate* t = &feri::render::mesh_template();
  int compared = 0;
  for (const auto& p : feri::landmark_feature_points()) {
    for (const auto& v : t->vertices) {
      if (v.fp != p.id) continue;
      std::vector<int> tl = v.landmark >= 0 ? std::vector<int>{v.landmark} : v.landmark_mean;
      if (tl.empty()) continue;
      EXPECT_EQ(tl, p.landmarks) << p.id << ": the tracker's map and the mesh template disagree";
      ++compared;
    }
  }
  EXPECT_GT(compared, 30);
}

TEST(LandmarkMap, ObservableFaps) {
  const auto obs = feri::observable_faps();
  for (int n : {3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 15, 19, 20, 21, 22, 31, 32, 33, 34, 35, 36, 37, 38, 48, 49, 50, 51,
                52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64})
    EXPECT_TRUE(obs[size_t(n - 1)]) << "FAP " << n << " should be observed";
  // Depth (14, 16, 17), chin boss (18), eyeballs and pupils (23-30), cheeks (39-42),
  // tongue (43-47), ears (65-68) and FAP 1/2: not observable from 2D landmarks.
  for (int n : {1, 2, 14, 16, 17, 18, 23, 24, 25, 26, 27, 28, 29, 30, 39, 40, 41, 42, 43, 44, 45, 46, 47, 65, 66, 67, 68})
    EXPECT_FALSE(obs[size_t(n - 1)]) << "FAP " << n << " cannot be observed";
}

TEST(LandmarkMap, OrientationOnARealPhoto) {
  auto photo = feri::data::find(Item::FranckPhoto);
  if (!photo) GTEST_SKIP() << "franck_01829.jpg is absent (run scripts/setup)";
  if (!feri::data::find(Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent (libdlib-data)";
  feri::render::LandmarkDetector det;
  cv::Mat img = feri::render::read_image_bgr8(*photo);
  auto faces = det.detect(img);
  ASSERT_EQ(faces.size(), 1u);
  const fap::FeaturePoints fp = feri::feature_points_from_landmarks(det.landmarks(img, faces[0].box));
  // Face frame: x to the face's left (the image's right), y up.
  EXPECT_GT(fp.at("3.5").x, fp.at("3.6").x);
  EXPECT_GT(fp.at("8.3").x, fp.at("8.4").x);
  EXPECT_GT(fp.at("4.1").y, fp.at("3.1").y);
  EXPECT_GT(fp.at("3.1").y, fp.at("3.3").y);
  EXPECT_GT(fp.at("9.15").y, fp.at("2.2").y);
  EXPECT_GT(fp.at("2.3").y, fp.at("2.1").y);
  const fap::Fapu u = fap::compute_fapu(fp);
  EXPECT_GT(u.es, 0);
  EXPECT_GT(u.irisd, 0);
  EXPECT_GT(u.mw, u.mns);
}

// ---------------------------------------------------------------------------------------
// Geometry

namespace {
// A plausible frontal face: dlib's landmarks of the franck photo when available, otherwise
// a hand-made layout good enough for the geometry tests.
std::vector<cv::Point2f> sample_face() {
  std::vector<cv::Point2f> lm(68);
  for (int i = 0; i <= 16; ++i) {
    double t = M_PI * (0.05 + 0.9 * i / 16.0);
    lm[i] = {float(200 - 90 * std::cos(t)), float(180 + 100 * std::sin(t) - 40)};
  }
  for (int i = 0; i < 5; ++i) lm[17 + i] = {float(130 + 14 * i), float(105 - 4 * (i < 3 ? i : 4 - i))};
  for (int i = 0; i < 5; ++i) lm[22 + i] = {float(214 + 14 * i), float(105 - 4 * (i > 1 ? 4 - i : i))};
  for (int i = 0; i < 4; ++i) lm[27 + i] = {200, float(120 + 14 * i)};
  for (int i = 0; i < 5; ++i) lm[31 + i] = {float(184 + 8 * i), float(178 + (i == 2 ? 3 : 0))};
  const float ex[2] = {160, 240};
  for (int e = 0; e < 2; ++e)
    for (int k = 0; k < 6; ++k) {
      double t = M_PI * k / 3.0;
      lm[36 + 6 * e + k] = {float(ex[e] - 15 * std::cos(t)), float(125 - 6 * std::sin(t))};
    }
  for (int k = 0; k < 12; ++k) {
    double t = M_PI * k / 6.0;
    lm[48 + k] = {float(200 - 32 * std::cos(t)), float(215 - 12 * std::sin(t))};
  }
  for (int k = 0; k < 8; ++k) {
    double t = M_PI * k / 4.0;
    lm[60 + k] = {float(200 - 26 * std::cos(t)), float(215 - 4 * std::sin(t))};
  }
  return lm;
}
}  // namespace

// The lids' flow windows (lid_windows.h): half a window off the eye opening, and the upper
// lids' windows less their share of the brows' motion relative to the eye corners.
TEST(LidWindows, UpperLidWindowsLoseTheBrowsLift) {
  std::vector<cv::Point2f> a = sample_face();
  for (int i = 17; i <= 26; ++i) a[size_t(i)].y = 100;  // flat brows
  const int window = 9;
  const std::vector<cv::Point2f> shift = feri::lid_window_shifts(a, window);
  for (int i : {37, 38, 43, 44}) EXPECT_NEAR(shift[size_t(i)].y, -4.5, 1e-4) << i;
  for (int i : {40, 41, 46, 47}) EXPECT_NEAR(shift[size_t(i)].y, 4.5, 1e-4) << i;
  EXPECT_EQ(shift[30], cv::Point2f(0, 0));

  // The face moves 2 px right and 1 down, the brows 6 px up besides: each upper lid's
  // window rises by its height over its distance below the brow of the 6 px.
  std::vector<cv::Point2f> b = a;
  for (cv::Point2f& p : b) p += cv::Point2f(2, 1);
  for (int i = 17; i <= 26; ++i) b[size_t(i)].y -= 6;
  std::vector<float> heights(68, 0.f);
  for (int i : {37, 38, 43, 44}) heights[size_t(i)] = 4;
  const std::vector<cv::Point2f> lift = feri::brow_lifts(a, b, {}, heights, window);
  for (int i = 0; i < 68; ++i) {
    const bool upper = i == 37 || i == 38 || i == 43 || i == 44;
    EXPECT_NEAR(lift[size_t(i)].x, 0, 1e-4) << i;
    EXPECT_NEAR(lift[size_t(i)].y, upper ? -6 * 4 / (a[size_t(i)].y - 100) : 0, 1e-4) << i;
  }
  // No lift where a brow point beside the lid did not track (37 lies between brows 18 and 19).
  std::vector<uchar> ok(68, 1);
  ok[18] = 0;
  EXPECT_EQ(feri::brow_lifts(a, b, ok, heights, window)[37], cv::Point2f(0, 0));
  EXPECT_NE(feri::brow_lifts(a, b, ok, heights, window)[44], cv::Point2f(0, 0));

  // A window's height is where its picture's slope is: at an edge a few pixels above lid 37
  // (bright above row 114, dark from it), half a window on flat skin.
  cv::Mat grey(300, 300, CV_8U, cv::Scalar(200));
  const float flat = feri::lid_window_heights(grey, a, window)[37];
  EXPECT_FLOAT_EQ(flat, 4.5f);
  grey.rowRange(114, 300).setTo(50);
  const float h = feri::lid_window_heights(grey, a, window)[37];
  EXPECT_GT(h, a[37].y - 114.5f);
  EXPECT_LT(h, a[37].y - 113.f);
  EXPECT_EQ(feri::lid_window_heights(grey, a, window)[30], 0.f);
}

TEST(Geometry, SimilarityFitRecoversAKnownTransform) {
  auto src = sample_face();
  feri::Similarity s{0.9 * std::cos(0.2), 0.9 * std::sin(0.2), 12, -7};
  std::vector<cv::Point2f> dst;
  for (auto p : src) dst.push_back(s(p));
  feri::Similarity f = feri::fit_similarity(src, dst);
  EXPECT_NEAR(f.scale(), 0.9, 1e-5);
  EXPECT_NEAR(f.angle(), 0.2, 1e-5);
  EXPECT_NEAR(f.tx, 12, 1e-2);
  auto back = feri::stabilise(dst, src);
  for (size_t i = 0; i < src.size(); ++i) EXPECT_NEAR(cv::norm(back[i] - src[i]), 0, 1e-2);
}

TEST(Geometry, EdgeCurvesAreDenseAndFollowTheLandmarks) {
  auto lm = sample_face();
  feri::render::CurvePoints c = feri::edge_curves(lm);
  for (int k = 0; k < feri::render::kNumCurves; ++k) {
    ASSERT_EQ(int(c[size_t(k)].size()), feri::render::kCurves[size_t(k)].samples) << feri::render::kCurves[size_t(k)].name;
    // Evenly spaced: no gap more than twice the mean spacing.
    double total = 0, worst = 0;
    const auto& v = c[size_t(k)];
    for (size_t i = 0; i < v.size(); ++i) {
      double d = cv::norm(v[(i + 1) % v.size()] - v[i]);
      total += d, worst = std::max(worst, d);
    }
    EXPECT_LT(worst, 2.0 * total / double(v.size())) << feri::render::kCurves[size_t(k)].name;
  }
  EXPECT_STREQ(feri::render::kCurves[0].name, "outline");
  EXPECT_STREQ(feri::render::kCurves[6].name, "mouth");
  // Sample 0 sits on the first control landmark: the outline starts at the jaw (0), the
  // mouth at the right corner (48), the left eye at its inner corner (42).
  EXPECT_NEAR(cv::norm(c[0][0] - lm[0]), 0, 1e-3);
  EXPECT_NEAR(cv::norm(c[6][0] - lm[48]), 0, 1e-3);
  EXPECT_NEAR(cv::norm(c[3][0] - lm[42]), 0, 1e-3);
  // The outline goes over the forehead: its highest point is above the brows.
  float top = 1e9, brow = 1e9;
  for (auto p : c[0]) top = std::min(top, p.y);
  for (int i = 17; i <= 26; ++i) brow = std::min(brow, lm[i].y);
  EXPECT_LT(top, brow - 20);
}

// A synthetic open mouth: upper lip rows 20-27, teeth 28-31, cavity 32-35, lower lip 36-45,
// skin around; the outer lip points on the lips' outer edges.
namespace {
struct SyntheticMouth {
  cv::Mat bgr = cv::Mat(60, 60, CV_8UC3, cv::Scalar(150, 170, 210));
  std::vector<cv::Point2f> lm = std::vector<cv::Point2f>(68, cv::Point2f(30, 30));
  SyntheticMouth(float inner_up, float inner_low) {
    bgr.rowRange(20, 28).setTo(cv::Scalar(90, 90, 170));
    bgr.rowRange(28, 32).setTo(cv::Scalar(200, 212, 220));
    bgr.rowRange(32, 36).setTo(cv::Scalar(40, 32, 80));
    bgr.rowRange(36, 46).setTo(cv::Scalar(100, 105, 185));
    const float x[3] = {20, 30, 40};
    const int outer_up[3] = {50, 51, 52}, up[3] = {61, 62, 63}, low[3] = {67, 66, 65}, outer_low[3] = {58, 57, 56};
    for (int i = 0; i < 3; ++i) {
      lm[size_t(outer_up[i])] = {x[i], 20};
      lm[size_t(up[i])] = {x[i], inner_up};
      lm[size_t(low[i])] = {x[i], inner_low};
      lm[size_t(outer_low[i])] = {x[i], 45.5f};
    }
  }
};
}  // namespace

TEST(InnerLips, EdgesOfAnOpenMouthFromColour) {
  // The inner points misplaced on the teeth and the cavity, as dlib does on the renderer's.
  SyntheticMouth m(30, 33);
  feri::refine_inner_lips(m.bgr, m.lm);
  for (int i : {61, 62, 63}) EXPECT_NEAR(m.lm[size_t(i)].y, 27.5, 0.5) << i;  // between rows 27 and 28
  for (int i : {65, 66, 67}) EXPECT_NEAR(m.lm[size_t(i)].y, 35.5, 0.5) << i;
}

TEST(InnerLips, MoveIntoTheMouthOnlyOverClearLip) {
  // Guesses inside the lips, clear lip colour up to the edges: they move to the edges.
  SyntheticMouth m(25, 40);
  feri::refine_inner_lips(m.bgr, m.lm);
  for (int i : {61, 62, 63}) EXPECT_NEAR(m.lm[size_t(i)].y, 27.5, 0.5) << i;
  for (int i : {65, 66, 67}) EXPECT_NEAR(m.lm[size_t(i)].y, 35.5, 0.5) << i;
  // Between the guess and the edge, a band 2 spreads from the lip's colour (lip by the
  // threshold, but as near as franck's teeth are to his lower lip): the guesses stay.
  SyntheticMouth t(23, 42);
  t.bgr.rowRange(24, 28).setTo(cv::Scalar(76, 76, 156));
  t.bgr.rowRange(36, 40).setTo(cv::Scalar(114, 119, 199));
  feri::refine_inner_lips(t.bgr, t.lm);
  for (int i : {61, 62, 63}) EXPECT_FLOAT_EQ(t.lm[size_t(i)].y, 23) << i;
  for (int i : {65, 66, 67}) EXPECT_FLOAT_EQ(t.lm[size_t(i)].y, 42) << i;
}

TEST(InnerLips, ClosedMouthAndImageEdgesLeaveThePointsAlone) {
  SyntheticMouth m(30, 33);
  m.bgr.rowRange(28, 36).setTo(cv::Scalar(90, 90, 170));  // lip all the way
  auto before = m.lm;
  feri::refine_inner_lips(m.bgr, m.lm);
  EXPECT_EQ(m.lm, before);
  // A mouth outside the image, and too few landmarks: nothing happens, nothing throws.
  for (auto& p : m.lm) p += cv::Point2f(500, 500);
  before = m.lm;
  feri::refine_inner_lips(m.bgr, m.lm);
  EXPECT_EQ(m.lm, before);
  std::vector<cv::Point2f> few(10);
  feri::refine_inner_lips(m.bgr, few);
  EXPECT_EQ(few.size(), 10u);
}

// A lip of the synthetic mouth scanned from `from` to `to` on its three columns: each edge
// at `edge`; then the lip's colour painted over `dent` (the middle's column, x 27-33), as the
// renderer's FAP 52 or 51 moves the middle alone: the middle's edge at `dented`, its
// neighbours' where they were.
static void expect_dent_read(SyntheticMouth& m, bool upper, float from, float to, float edge, cv::Rect dent, float dented) {
  const std::array<float, 3> f{from, from, from}, t{to, to, to};
  std::array<float, 3> e = feri::outer_lip_edges(m.bgr, m.lm, upper, f, t, 3);
  for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(e[k], edge, 0.3) << k;
  m.bgr(dent).setTo(cv::Scalar(150, 170, 210));
  e = feri::outer_lip_edges(m.bgr, m.lm, upper, f, t, 3);
  EXPECT_NEAR(e[1], dented, 0.3);
  EXPECT_NEAR(e[0], edge, 0.3);
  EXPECT_NEAR(e[2], edge, 0.3);
}

// The lower lip of the synthetic mouth ends at row 45 over the skin (its edge between rows
// 45 and 46); a dent lowers it under the middle (57) by 4 rows.
TEST(OuterLips, TheLowerLipsEdgeUnderItsMiddleAndMidpoints) {
  SyntheticMouth m(25, 40);
  expect_dent_read(m, false, 39, 53.5f, 45.5f, cv::Rect(27, 42, 7, 4), 41.5f);
  // The skin below the dent a little darker (a shadow under the lip): the edge holds.
  m.bgr.rowRange(50, 60).setTo(cv::Scalar(120, 140, 180));
  EXPECT_NEAR(feri::outer_lip_edges(m.bgr, m.lm, false, {39, 39, 39}, {53.5f, 53.5f, 53.5f}, 3)[1], 41.5, 0.3);
}

TEST(OuterLips, TheUpperLipsEdgeOverItsMiddleAndPeaks) {
  // The upper lip starts at row 20 under the skin (its edge between rows 19 and 20); a dent
  // lowers it over the middle (51) by 4 rows.
  SyntheticMouth m(25, 40);
  expect_dent_read(m, true, 25, 12, 19.5f, cv::Rect(27, 20, 7, 4), 23.5f);
}

TEST(OuterLips, TheUpperLipsEdgeAtLowContrastReadOnlyWhereAsked) {
  // The skin over the upper lip 2.4 of the lip colour's spreads from it (17 levels lighter):
  // the contrast of a thin, soft upper lip on a smile, which wavers about 3 from frame to
  // frame. At 3 spreads (the key frame's test) no reading; at 1.5 (the upper lip's test on
  // the frames after a clear key frame) the edge, where a clearer skin puts it.
  SyntheticMouth m(25, 40);
  m.bgr.rowRange(0, 20).setTo(cv::Scalar(107, 107, 187));
  const std::array<float, 3> from{25, 25, 25}, to{12, 12, 12};
  for (float e : feri::outer_lip_edges(m.bgr, m.lm, true, from, to, 3)) EXPECT_TRUE(std::isnan(e));
  const std::array<float, 3> e = feri::outer_lip_edges(m.bgr, m.lm, true, from, to, 1.5f);
  for (size_t k = 0; k < 3; ++k) EXPECT_NEAR(e[k], 19.5, 0.3) << k;
  // Skin nearer still (within 1.5 spreads): no reading at 1.5 either.
  m.bgr.rowRange(0, 20).setTo(cv::Scalar(99, 99, 179));
  for (float e1 : feri::outer_lip_edges(m.bgr, m.lm, true, from, to, 1.5f)) EXPECT_TRUE(std::isnan(e1));
}

TEST(OuterLips, NoClearEdgeNoReading) {
  // Skin within 3 spreads of the lip's colour (a soft, low-contrast lip): no reading.
  SyntheticMouth m(25, 40);
  m.bgr.rowRange(46, 60).setTo(cv::Scalar(104, 109, 189));
  const std::array<float, 3> top{39, 39, 39}, bottom{53.5f, 53.5f, 53.5f};
  for (float e : feri::outer_lip_edges(m.bgr, m.lm, false, top, bottom, 3)) EXPECT_TRUE(std::isnan(e));
  // Lip all the way down the scan, a scan too short, a mouth outside the image, too few
  // landmarks: no reading, nothing throws.
  SyntheticMouth n(25, 40);
  for (float e : feri::outer_lip_edges(n.bgr, n.lm, false, {37, 37, 37}, {44, 44, 44}, 3)) EXPECT_TRUE(std::isnan(e));
  for (float e : feri::outer_lip_edges(n.bgr, n.lm, false, {44, 44, 44}, {47, 47, 47}, 3)) EXPECT_TRUE(std::isnan(e));
  for (auto& p : n.lm) p += cv::Point2f(500, 500);
  for (float e : feri::outer_lip_edges(n.bgr, n.lm, false, top, bottom, 3)) EXPECT_TRUE(std::isnan(e));
  std::vector<cv::Point2f> few(10);
  for (float e : feri::outer_lip_edges(n.bgr, few, false, top, bottom, 3)) EXPECT_TRUE(std::isnan(e));
}

// The columns of the mouth: {inner upper, inner lower, outer upper, outer lower} landmarks of
// FAPs 4/5 (and 51/52), 8/10 (55/57), 9/11 (56/58).
constexpr size_t kLipColumns[3][4] = {{62, 66, 51, 57}, {63, 65, 53, 56}, {61, 67, 49, 58}};

TEST(InnerLips, MoveTowardsTheirLipsBodies) {
  // sample_face's inter-ocular distance is 80 px: lips open from 4 px, fully from 8, and an
  // open mouth's inner edges are taken alone from 4 px off their lips' bodies, fully from 6.
  auto neutral = sample_face();
  for (const auto& c : kLipColumns) neutral[c[1]].y = neutral[c[0]].y;  // the lips meet
  auto moved = [&](float outer_up, float outer_low, float gap) {
    auto lm = neutral;
    for (const auto& c : kLipColumns) lm[c[2]].y += outer_up, lm[c[3]].y += outer_low, lm[c[1]].y += gap;
    return lm;
  };
  // Pressed: the outer lips come 3 and 2 px nearer, the contact line stays. The inner
  // points pass each other, 0.65 of the way to their bodies.
  auto lm = moved(3, -2, 0);
  feri::move_towards_lip_bodies(lm, neutral);
  for (const auto& c : kLipColumns) {
    EXPECT_NEAR(lm[c[0]].y, neutral[c[0]].y + 0.65f * 3, 1e-4) << c[0];
    EXPECT_NEAR(lm[c[1]].y, neutral[c[1]].y - 0.65f * 2, 1e-4) << c[1];
  }
  // Still closed while the outer lips move apart (thicker lips): the inner points stay on
  // the contact line, which the picture shows.
  lm = moved(-2, 2, 0);
  feri::move_towards_lip_bodies(lm, neutral);
  for (const auto& c : kLipColumns) {
    EXPECT_FLOAT_EQ(lm[c[0]].y, neutral[c[0]].y) << c[0];
    EXPECT_FLOAT_EQ(lm[c[1]].y, neutral[c[1]].y) << c[1];
  }
  // Open 16 px (the lower lip down with the jaw), both outer lips 1 px further down, the
  // inner edges seen further still: 2 px, weighed; 8 px, taken alone (the bodies have lost
  // the lips); 5 px, halfway between the two.
  for (const auto& [seen, moves] : {std::pair{2.f, 0.35f * 2}, {8.f, 8.f}, {5.f, 0.5f * (0.35f * 5 + 5)}}) {
    lm = moved(1, 17, 16);
    for (const auto& c : kLipColumns) lm[c[0]].y += 1 + seen, lm[c[1]].y += 1 + seen;
    feri::move_towards_lip_bodies(lm, neutral);
    for (const auto& c : kLipColumns) {
      EXPECT_NEAR(lm[c[0]].y, neutral[c[0]].y + 1 + moves, 1e-4) << c[0] << " seen " << seen;
      EXPECT_NEAR(lm[c[1]].y, neutral[c[1]].y + 17 + moves, 1e-4) << c[1] << " seen " << seen;
    }
  }
  // Too few landmarks, or a neutral frame of another size: nothing happens.
  std::vector<cv::Point2f> few(10);
  feri::move_towards_lip_bodies(few, neutral);
  EXPECT_EQ(few, std::vector<cv::Point2f>(10));
  lm = moved(3, -2, 0);
  const auto before = lm;
  feri::move_towards_lip_bodies(lm, std::span(neutral).first(20));
  EXPECT_EQ(lm, before);
}

TEST(Geometry, HeadPoseSigns) {
  const cv::Size image(400, 320);
  auto lm = sample_face();
  const feri::HeadPose p0 = feri::estimate_pose(lm, image);
  EXPECT_NEAR(p0.roll, 0, 1e-6);
  // Roll to the face's right: the face's left eye (image right) goes up, i.e. the picture
  // turns counter-clockwise on screen.
  {
    auto r = lm;
    const double a = -0.15;  // image rotation (y down): negative is counter-clockwise on screen
    for (auto& p : r) {
      cv::Point2f d = p - cv::Point2f(200, 160);
      p = cv::Point2f(200, 160) + cv::Point2f(float(std::cos(a) * d.x - std::sin(a) * d.y), float(std::sin(a) * d.x + std::cos(a) * d.y));
    }
    EXPECT_NEAR(feri::estimate_pose(r, image).roll - p0.roll, 0.15, 1e-3);
  }
  // Yaw to the face's left: the nose moves towards the image's right.
  {
    auto y = lm;
    for (int i = 27; i <= 35; ++i) y[i].x += 6 + (i == 30 ? 4 : 0);
    EXPECT_GT(feri::estimate_pose(y, image).yaw - p0.yaw, 0.03);
  }
  // Pitch down: the nose tip moves down relative to the eyes.
  {
    auto d = lm;
    for (int i = 28; i <= 35; ++i) d[i].y += 6;
    EXPECT_GT(feri::estimate_pose(d, image).pitch - p0.pitch, 0.03);
  }
}

// The renderer and the tracker agree on the head-pose conventions (spec/faps.tsv: yaw 49
// positive to the face's left = the nose to the image's right, pitch 48 positive down, roll
// 50 positive to the face's right): the default face deformed by render::Deformer, its
// landmark vertices read back by the tracker's pose estimates.
TEST(Geometry, PoseOfTheRenderersDeformedLandmarks) {
  if (!feri::data::find(Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent (default face)";
  const auto [face, vertex] = renderer_face();
  const feri::render::Deformer d(face);
  auto landmarks = [&](double pitch, double yaw, double roll) {
    fap::Frame f;
    for (int k = 3; k <= fap::kNumFaps; ++k) f.set(k, 0);
    f.set(48, pitch / fap::Fapu::au), f.set(49, yaw / fap::Fapu::au), f.set(50, roll / fap::Fapu::au);
    const auto out = d.deform(f);
    std::vector<cv::Point2f> lm;
    for (int v : vertex) lm.push_back(out[size_t(v)]);
    return lm;
  };
  const auto n = landmarks(0, 0, 0);
  const cv::Size image(face.photo.width, face.photo.height);
  const feri::HeadPose p0 = feri::estimate_pose(n, image);
  const feri::NeutralPose np(n);
  // Yaw > 0: the nose tip moves to the image's right; both estimates read yaw > 0.
  const auto y = landmarks(0, 0.1, 0);
  EXPECT_GT(y[30].x - n[30].x, 0.05 * feri::inter_ocular(n));
  EXPECT_GT(feri::estimate_pose(y, image).yaw - p0.yaw, 0.02);
  // The renderer's own model (template depths, weak perspective) reads the angles back.
  for (auto [pitch, yaw, roll] : {std::tuple{0.0, 0.1, 0.0}, {0.0, -0.1, 0.0}, {0.08, 0.0, 0.0}, {-0.05, 0.06, 0.05}}) {
    const auto lm = landmarks(pitch, yaw, roll);
    const feri::RelativePose r = np.fit(lm);
    EXPECT_NEAR(r.yaw, yaw, 0.015 + 0.1 * std::abs(yaw)) << pitch << " " << yaw << " " << roll;
    EXPECT_NEAR(r.pitch, pitch, 0.015 + 0.1 * std::abs(pitch)) << pitch << " " << yaw << " " << roll;
    EXPECT_NEAR(r.roll, roll, 0.005) << pitch << " " << yaw << " " << roll;
    EXPECT_NEAR(r.scale, 1, 0.01);
    // Undoing the pose brings every landmark off the outline back to its neutral place.
    const auto back = np.stabilise(lm, r);
    for (int i = 17; i < 68; ++i) EXPECT_LT(cv::norm(back[size_t(i)] - n[size_t(i)]), 1.0) << "landmark " << i;
  }
  const feri::RelativePose z = np.fit(n);
  EXPECT_NEAR(z.yaw, 0, 1e-6);
  EXPECT_NEAR(z.pitch, 0, 1e-6);
  EXPECT_NEAR(z.roll, 0, 1e-6);
}
