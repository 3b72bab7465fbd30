// The wrinkle layer in the render path (issue 6) against a straightforward reference kept
// here: per frame, the SVR formula of spec/feri-model.md in double, R = mean + basis * c on
// the model's pixels (1 elsewhere), a Gaussian blur of R, the target's W from wrinkle_mask,
// and every model triangle mapped pixel by pixel with a bilinear sample of R. The layer
// precomputes and shortcuts all of this; it must render the same within rounding.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <random>

#include "feri/wrinkle/masks.h"
#include "feri/wrinkle/ratio_image.h"
#include "feri/wrinkle/svr.h"
#include "feri/wrinkle/wrinkle_layer.h"
#include "feri/wrinkle/model_file.h"
#include "feri/wrinkle/train_video.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/bilinear.h"
#include "render/composite.h"
#include "render/data_paths.h"
#include "render/default_face.h"
#include "render/deform.h"
#include "render/image_io.h"

namespace {

using namespace feri;

// The coefficients by the spec's formula, in double.
std::vector<double> reference_coefficients(const WrinkleModel& m, const fap::Frame& f) {
  const FapVector raw = fap_vector(f);
  std::vector<double> x(kFapDims), c;
  for (int d = 0; d < kFapDims; ++d) x[size_t(d)] = (double(raw[size_t(d)]) - m.norm.mean[size_t(d)]) * m.norm.inv_std[size_t(d)];
  for (const SvrComponent& s : m.svr.components) {
    double sum = 0;
    for (size_t i = 0; i < s.sv.size(); ++i) {
      double d2 = 0;
      for (int d = 0; d < kFapDims; ++d) {
        const double t = double(m.svr.sv(s.sv[i], d)) - x[size_t(d)];
        d2 += t * t;
      }
      sum += double(s.alpha[i]) * std::exp(-s.params.gamma * d2);
    }
    c.push_back((sum - s.rho) * s.y_std + s.y_mean);
  }
  return c;
}

cv::Mat reference_ratio(const WrinkleModel& m, const fap::Frame& f, const WrinkleOptions& o) {
  const std::vector<double> c = o.mean_only ? std::vector<double>(size_t(m.components()), 0.0) : reference_coefficients(m, f);
  cv::Mat R(m.canonical, CV_32F, cv::Scalar(1));
  for (size_t i = 0; i < m.pixels.size(); ++i) {
    double v = m.mean(Eigen::Index(i));
    for (int k = 0; k < m.components(); ++k) v += double(m.basis(Eigen::Index(i), k)) * c[size_t(k)];
    R.ptr<float>(0)[m.pixels[i]] = float(v);
  }
  if (o.sigma > 0) cv::GaussianBlur(R, R, {0, 0}, o.sigma, o.sigma, cv::BORDER_REPLICATE);
  if (o.strength != 1.0f) cv::pow(R, o.strength, R);
  return R;
}

// The target's wrinkle region on the deformed mesh (the whole image as the region of interest).
cv::Mat target_w(const render::FaceModel& face, const std::vector<cv::Point2f>& d, cv::Size size) {
  cv::Mat w;
  wrinkle_mask(mesh_curves(face.mesh, d), size, {0, 0, size.width, size.height}, w);
  return w;
}

void reference_apply(const WrinkleModel& m, const render::FaceModel& face, const WrinkleOptions& o, cv::Mat& bgr,
                     const std::vector<cv::Point2f>& d, const fap::Frame& f) {
  const cv::Mat R = reference_ratio(m, f, o);
  const cv::Mat w = target_w(face, d, bgr.size());
  for_each_mapped_pixel(d, m.mesh, m.triangles, {0, 0, bgr.cols, bgr.rows}, [&](int x, int y, float u, float v) {
    if (!w.at<uchar>(y, x)) return;
    const float r = feri::render::sample_bilinear(R, u, v);
    cv::Vec3b& px = bgr.at<cv::Vec3b>(y, x);
    for (int ch = 0; ch < 3; ++ch) px[ch] = cv::saturate_cast<uchar>(float(px[ch]) * r);
  });
}

struct Scene {
  render::FaceModel face;
  cv::Mat photo;
  RatioExtractor* extractor = nullptr;
  std::vector<fap::Frame> frames;
  std::vector<std::vector<cv::Point2f>> deformed;
  std::vector<cv::Mat> rendered;  // geometry only
};

// A synthetic model on the face's own reference geometry: smooth mean and eigen FERIs of a
// few percent (enough to saturate bright pixels), and an SVR bank with two gammas over
// random support vectors, as `feri train` would write it.
WrinkleModel synthetic_model(const RatioExtractor& ex, const render::FaceModel& face, int k, uint32_t seed) {
  WrinkleModel m;
  m.canonical = ex.options().canonical;
  m.mesh = ex.canonical_mesh();
  for (const auto& t : face.mesh.triangles)
    if (t.region == render::Region::Skin) m.triangles.push_back(t.v);
  const cv::Mat& W = ex.reference_masks().W;
  for (int y = 0; y < W.rows; ++y)
    for (int x = 0; x < W.cols; ++x)
      if (W.at<uchar>(y, x)) m.pixels.push_back(y * W.cols + x);
  const Eigen::Index p = Eigen::Index(m.pixels.size());
  m.mean.resize(p);
  m.basis.resize(p, k);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> phase(0, 6.28);
  for (Eigen::Index i = 0; i < p; ++i) {
    const double x = m.pixels[size_t(i)] % m.canonical.width, y = m.pixels[size_t(i)] / m.canonical.width;
    m.mean(i) = float(1.0 + 0.08 * std::sin(x / 6.0) * std::cos(y / 9.0));
  }
  for (int c = 0; c < k; ++c) {
    const double a = phase(rng), b = phase(rng), fx = 3 + c, fy = 4 + 0.5 * c;
    for (Eigen::Index i = 0; i < p; ++i) {
      const double x = m.pixels[size_t(i)] % m.canonical.width, y = m.pixels[size_t(i)] / m.canonical.width;
      m.basis(i, c) = float(0.06 * std::sin(x / fx + a) * std::cos(y / fy + b));
    }
  }
  m.variances = Eigen::VectorXf::Ones(k);
  // Inputs: the FAPs the scene varies, standardised.
  for (int d = 0; d < kFapDims; ++d) m.norm.inv_std[size_t(d)] = 0;
  for (int n : {3, 12, 13, 31, 32, 33, 34, 35, 36, 53, 54, 59, 60}) {
    m.norm.mean[size_t(n - 1)] = 60;
    m.norm.inv_std[size_t(n - 1)] = 1 / 50.0f;
  }
  const int nsv = 60;
  m.svr.sv.resize(nsv, kFapDims);
  m.svr.sv.setZero();
  std::normal_distribution<float> g(0, 1);
  for (int j = 0; j < nsv; ++j)
    for (int d = 0; d < kFapDims; ++d)
      if (m.norm.inv_std[size_t(d)] != 0) m.svr.sv(j, d) = g(rng);
  std::uniform_int_distribution<int> pick(0, nsv - 1);
  for (int c = 0; c < k; ++c) {
    SvrComponent s;
    s.params.gamma = c % 2 ? 0.05 : 0.02;
    s.rho = 0.1 * g(rng);
    s.y_mean = 0.2 * g(rng);
    s.y_std = 1.5;
    for (int j = 0; j < nsv; ++j)
      if (pick(rng) % 3 == 0) {
        s.sv.push_back(j);
        s.alpha.push_back(0.6f * g(rng));
      }
    m.svr.components.push_back(std::move(s));
  }
  m.info.source = "synthetic";
  return m;
}

class WrinkleLayerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!data::find(data::Item::DefaultFace) || !data::find(data::Item::DlibLandmarks)) return;
    s_ = new Scene;
    s_->face = render::default_face();
    s_->photo = render::read_image_bgr8(s_->face.photo.path);
    std::vector<cv::Point2f> rest;
    std::vector<render::Tri> tris;
    for (const auto& v : s_->face.mesh.vertices) rest.push_back(v.p);
    for (const auto& t : s_->face.mesh.triangles) tris.push_back(t.v);
    s_->extractor = new RatioExtractor(s_->photo, mesh_curves(s_->face.mesh, rest), rest, tris);
    render::Deformer deformer(s_->face);
    render::Compositor comp(s_->face, s_->photo, 1);
    // Brow raise, smile, jaw, lip stretch at varied strengths (the bench's sequence).
    for (int i = 0; i < 6; ++i) {
      fap::Frame g;
      for (int n = 1; n <= fap::kNumFaps; ++n) g.set(n, 0);
      const double t = 0.9 * i;
      for (int n = 31; n <= 36; ++n) g.set(n, 150 * (0.5 + 0.5 * std::sin(1.3 * t)));
      for (int n : {12, 13, 59, 60}) g.set(n, 120 * (0.5 + 0.5 * std::sin(0.7 * t + 1)));
      for (int n : {53, 54}) g.set(n, 80 * (0.5 + 0.5 * std::sin(0.9 * t)));
      g.set(3, 200 * (0.5 + 0.5 * std::sin(2.1 * t)));
      g = fap::expand_high_level(g);
      std::vector<cv::Point2f> d;
      deformer.deform(g, d);
      cv::Mat out;
      comp.render(d, g, out);
      s_->frames.push_back(g);
      s_->deformed.push_back(d);
      s_->rendered.push_back(out.clone());
    }
  }
  static void TearDownTestSuite() {
    if (s_) delete s_->extractor;
    delete s_;
    s_ = nullptr;
  }
  void SetUp() override {
    if (!s_) GTEST_SKIP() << "grace_hopper.jpg or dlib's model not installed (scripts/setup)";
  }

  struct Diff {
    long pixels = 0, off = 0;  // channel values in W, and values (anywhere) that differ
    int max = 0;
  };
  // The layer against the reference on every scene frame (whole frames compared).
  static Diff compare(const std::shared_ptr<const WrinkleModel>& m, const WrinkleOptions& o) {
    WrinkleLayer layer(m, s_->face, o);
    Diff d;
    for (size_t i = 0; i < s_->frames.size(); ++i) {
      cv::Mat fast = s_->rendered[i].clone(), ref = s_->rendered[i].clone();
      layer.apply(fast, s_->deformed[i], s_->frames[i]);
      reference_apply(*m, s_->face, o, ref, s_->deformed[i], s_->frames[i]);
      cv::Mat a;
      cv::absdiff(fast, ref, a);
      double mx = 0;
      cv::minMaxLoc(a.reshape(1), nullptr, &mx);
      d.max = std::max(d.max, int(mx));
      d.off += cv::countNonZero(a.reshape(1));
      d.pixels += 3L * cv::countNonZero(target_w(s_->face, s_->deformed[i], a.size()));
      // The frame really changed (the comparison is not of two untouched copies).
      EXPECT_GT(cv::norm(ref, s_->rendered[i], cv::NORM_L1), 1000.0);
    }
    return d;
  }

  static Scene* s_;
};
Scene* WrinkleLayerTest::s_ = nullptr;

// Tolerance: no channel value more than 1 grey level off the reference, and at most 0.1% of
// W's values off at all: float rounding (the blur applied before or after the weighted sum,
// float or double sums) moves only the odd value across a rounding boundary.
TEST_F(WrinkleLayerTest, MatchesTheReferenceImplementation) {
  auto m = std::make_shared<const WrinkleModel>(synthetic_model(*s_->extractor, s_->face, 6, 7));
  // The last options run the layer on three threads (two helpers).
  for (const WrinkleOptions& o : {WrinkleOptions{}, WrinkleOptions{0.0, 1.0f, false}, WrinkleOptions{2.0, 1.5f, false},
                                  WrinkleOptions{1.0, 1.0f, true}, WrinkleOptions{1.0, 1.0f, false, 3}}) {
    const Diff d = compare(m, o);
    SCOPED_TRACE("sigma " + std::to_string(o.sigma) + " strength " + std::to_string(o.strength));
    std::printf("layer vs reference (sigma %.1f, strength %.1f%s, %d threads): %ld of %ld values differ, max %d\n",
                o.sigma, o.strength, o.mean_only ? ", mean only" : "", o.threads, d.off, d.pixels, d.max);
    EXPECT_LE(d.max, 1);
    EXPECT_LE(double(d.off), 1e-3 * double(d.pixels));
  }
}

// The default model (franck.mp4), when the setup step has cached it.
TEST_F(WrinkleLayerTest, MatchesTheReferenceWithTheDefaultModel) {
  const auto path = default_wrinkle_model_path();
  if (!std::filesystem::exists(path)) {
    // .ci/run trains it before the tests: in CI its absence is a failure, not a skip.
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true") FAIL() << path << " is not cached: .ci/run should have trained it";
    GTEST_SKIP() << path << " not cached (`feri render --feri default` trains it)";
  }
  auto m = std::make_shared<const WrinkleModel>(load_model(path));
  const Diff d = compare(m, {});
  std::printf("layer vs reference (default model): %ld of %ld values differ, max %d\n", d.off, d.pixels, d.max);
  EXPECT_LE(d.max, 1);
  EXPECT_LE(double(d.off), 1e-3 * double(d.pixels));
}

TEST_F(WrinkleLayerTest, PixelsOutsideTheWrinkleRegionNeverChange) {
  // A strong ratio everywhere, so that any pixel the layer touched outside W would show.
  WrinkleModel strong = synthetic_model(*s_->extractor, s_->face, 4, 11);
  strong.mean.setConstant(0.5f);
  auto m = std::make_shared<const WrinkleModel>(std::move(strong));
  WrinkleLayer layer(m, s_->face, {});
  for (size_t i = 0; i < s_->frames.size(); ++i) {
    cv::Mat out = s_->rendered[i].clone();
    layer.apply(out, s_->deformed[i], s_->frames[i]);
    const cv::Mat w = target_w(s_->face, s_->deformed[i], out.size());
    cv::Mat changed;
    cv::absdiff(out, s_->rendered[i], changed);
    cv::cvtColor(changed, changed, cv::COLOR_BGR2GRAY);
    cv::threshold(changed, changed, 0, 255, cv::THRESH_BINARY);  // > 0
    cv::Mat outside;
    cv::bitwise_and(changed, ~w, outside);
    EXPECT_EQ(cv::countNonZero(outside), 0) << "frame " << i;
    EXPECT_GT(cv::countNonZero(changed), 0.5 * cv::countNonZero(w)) << "frame " << i;  // and W did darken
  }
}

TEST_F(WrinkleLayerTest, UnitRatioChangesNothing) {
  // Coefficients that rebuild R = 1: a mean of 1 and eigen FERIs that the SVR weights by 0.
  WrinkleModel unit = synthetic_model(*s_->extractor, s_->face, 5, 3);
  unit.mean.setOnes();
  for (SvrComponent& c : unit.svr.components) {
    std::fill(c.alpha.begin(), c.alpha.end(), 0.0f);
    c.rho = 0;
    c.y_mean = 0;
  }
  auto m = std::make_shared<const WrinkleModel>(std::move(unit));
  for (double sigma : {0.0, 1.0, 2.5}) {
    WrinkleLayer layer(m, s_->face, {sigma, 1.0f, false});
    for (size_t i = 0; i < s_->frames.size(); ++i) {
      cv::Mat out = s_->rendered[i].clone();
      layer.apply(out, s_->deformed[i], s_->frames[i]);
      EXPECT_EQ(cv::norm(out, s_->rendered[i], cv::NORM_INF), 0.0) << "sigma " << sigma << " frame " << i;
    }
  }
}

TEST_F(WrinkleLayerTest, SvrPredictionIsTheSpecFormula) {
  const WrinkleModel m = synthetic_model(*s_->extractor, s_->face, 7, 5);
  std::vector<float> c(size_t(m.components())), p(c.size()), scratch;
  SvrPredictor predictor(m.svr);
  double spread = 0;
  for (const fap::Frame& f : s_->frames) {
    m.coefficients(f, c.data(), scratch);
    float x[kFapDims];
    m.norm.apply(fap_vector(f), x);
    predictor.predict(x, p.data());
    const std::vector<double> ref = reference_coefficients(m, f);
    for (size_t k = 0; k < c.size(); ++k) {
      EXPECT_NEAR(c[k], ref[k], 1e-4 * (1 + std::abs(ref[k]))) << k;  // SvrBank::predict
      EXPECT_NEAR(p[k], ref[k], 1e-4 * (1 + std::abs(ref[k]))) << k;  // the render path's SvrPredictor
      spread = std::max(spread, std::abs(ref[k] - ref[0]));
    }
  }
  EXPECT_GT(spread, 0.1);  // the coefficients are not all alike (the check has something to see)
}

TEST_F(WrinkleLayerTest, WrongSizesAreClearErrors) {
  auto m = std::make_shared<const WrinkleModel>(synthetic_model(*s_->extractor, s_->face, 2, 1));
  WrinkleLayer layer(m, s_->face, {});
  cv::Mat out = s_->rendered[0].clone();
  std::vector<cv::Point2f> short_mesh(s_->deformed[0].begin(), s_->deformed[0].end() - 1);
  EXPECT_THROW(layer.apply(out, short_mesh, s_->frames[0]), std::invalid_argument);
  cv::Mat gray(out.size(), CV_8U, cv::Scalar(128));
  EXPECT_THROW(layer.apply(gray, s_->deformed[0], s_->frames[0]), std::invalid_argument);
}

}  // namespace

// The render path (apply_to_photo: wrinkles multiplied onto the photo, then warped with the
// skin) against the frame path (apply: onto the finished frame through the composed map).
// They differ where the warp resamples R a second time and along W's edge (the rest W
// carried by the mesh against W of the deformed curves), so the bar is on the wrinkle
// itself: the same darkening, within half a grey level on average and 2 on 99% of W's
// values, well under the wrinkles' own depth of several grey levels.
TEST_F(WrinkleLayerTest, PhotoPathRendersWhatTheFramePathRenders) {
  auto m = std::make_shared<const WrinkleModel>(synthetic_model(*s_->extractor, s_->face, 6, 7));
  WrinkleLayer frame_layer(m, s_->face, {});
  render::Deformer deformer(s_->face);
  render::Compositor photo_path(s_->face, s_->photo, 1);
  photo_path.add_source_layer(make_wrinkle_source_layer(m, s_->face, {}));
  for (size_t i = 0; i < s_->frames.size(); ++i) {
    cv::Mat a = s_->rendered[i].clone(), b;
    frame_layer.apply(a, s_->deformed[i], s_->frames[i]);
    photo_path.render(s_->deformed[i], s_->frames[i], b);
    cv::Mat w = target_w(s_->face, s_->deformed[i], a.size()), inner, diff, changed;
    cv::erode(w, inner, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));  // off W's edge
    cv::absdiff(a, b, diff);
    cv::absdiff(a, s_->rendered[i], changed);
    const cv::Mat d1 = diff.reshape(1), c1 = changed.reshape(1);
    cv::Mat inner3;
    cv::merge(std::vector<cv::Mat>(3, inner), inner3);
    const cv::Mat m1 = inner3.reshape(1);
    std::vector<uchar> values;
    for (int y = 0; y < d1.rows; ++y)
      for (int x = 0; x < d1.cols; ++x)
        if (m1.at<uchar>(y, x)) values.push_back(d1.at<uchar>(y, x));
    ASSERT_FALSE(values.empty());
    std::sort(values.begin(), values.end());
    const double mean = cv::mean(d1, m1)[0], p99 = values[values.size() * 99 / 100];
    std::printf("frame %zu: photo path vs frame path inside W: mean %.3f, 99th percentile %.0f, the wrinkles' own mean %.2f\n",
                i, mean, p99, cv::mean(c1, m1)[0]);
    EXPECT_LT(mean, 0.5);
    EXPECT_LE(p99, 2.0);
    EXPECT_GT(cv::mean(c1, m1)[0], 2 * mean) << "the wrinkles themselves must be larger than the difference";
    // Outside the face the photo path leaves the frame exactly as the geometry renders it.
    cv::Mat outside;
    cv::dilate(w, outside, cv::getStructuringElement(cv::MORPH_RECT, {9, 9}));
    cv::bitwise_not(outside, outside);
    cv::Mat g;
    cv::absdiff(b, s_->rendered[i], g);
    cv::Mat g1;
    cv::cvtColor(g, g1, cv::COLOR_BGR2GRAY);
    EXPECT_EQ(cv::countNonZero(g1 & outside), 0);
  }
}

// The render path's AVX2 loops (used when the CPU has AVX2), here on two threads, do the
// baseline loops' arithmetic, but R = mean + basis * c is summed in another order than Eigen's: a pixel may
// round the other way, never by more than one grey level.
TEST_F(WrinkleLayerTest, Avx2AndBaselinePhotoPathsAgree) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "this CPU has no AVX2: there is no AVX2 path to compare";
  auto m = std::make_shared<const WrinkleModel>(synthetic_model(*s_->extractor, s_->face, 6, 7));
  WrinkleOptions base, split;
  base.avx2 = false;
  split.threads = 2;  // the runs in two parts on two threads
  WrinkleLayer fast(m, s_->face, split), plain(m, s_->face, base);
  cv::Mat a = s_->photo.clone(), b = s_->photo.clone(), diff;
  for (size_t i = 0; i < s_->frames.size(); ++i) {
    fast.apply_to_photo(s_->photo, a, s_->frames[i]);
    plain.apply_to_photo(s_->photo, b, s_->frames[i]);
    cv::absdiff(a, b, diff);
    cv::Mat moved;
    cv::absdiff(a, s_->photo, moved);
    const cv::Mat changed = moved.reshape(1) > 0;
    EXPECT_LE(cv::norm(diff, cv::NORM_INF), 1.0) << "frame " << i;
    EXPECT_LE(cv::countNonZero(diff.reshape(1)), 0.01 * cv::countNonZero(changed)) << "frame " << i;
    EXPECT_GT(cv::countNonZero(changed), 10000) << "frame " << i;  // the wrinkles are there
  }
}
