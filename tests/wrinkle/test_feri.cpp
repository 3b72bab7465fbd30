// Tests of the FERI wrinkle model (issue 6).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "feri/wrinkle/masks.h"
#include "feri/wrinkle/pca.h"
#include "feri/wrinkle/polar_spline.h"
#include "feri/wrinkle/ratio_image.h"
#include "feri/wrinkle/svr.h"
#include "feri/wrinkle/wrinkle_layer.h"
#include "feri/wrinkle/evaluate.h"
#include "feri/wrinkle/model_file.h"
#include "feri/wrinkle/trainer.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/composite.h"
#include "render/data_paths.h"
#include "render/default_face.h"
#include "render/deform.h"
#include "render/image_io.h"

namespace {

using namespace feri;

std::vector<cv::Point2f> circle(cv::Point2f c, float r, int n, double phase = 0.3) {
  std::vector<cv::Point2f> p;
  for (int i = 0; i < n; ++i) {
    const double t = phase + 2 * std::numbers::pi * i / n;
    p.emplace_back(float(c.x + r * std::cos(t)), float(c.y + r * std::sin(t)));
  }
  return p;
}

TEST(PolarSpline, SampledCircleWithinHalfPixel) {
  for (int n : {8, 12, 40, 200}) {
    const cv::Point2f c(50.3f, 61.7f);
    const PolarSpline s = PolarSpline::fit(circle(c, 30, n));
    EXPECT_NEAR(s.centroid().x, c.x, 0.5);
    EXPECT_NEAR(s.centroid().y, c.y, 0.5);
    for (const cv::Point2f& p : s.sample(720)) EXPECT_NEAR(std::hypot(p.x - c.x, p.y - c.y), 30.0, 0.5) << n;
  }
}

TEST(PolarSpline, EllipseThroughItsPoints) {
  std::vector<cv::Point2f> e;
  for (int i = 0; i < 64; ++i) {
    const double t = 2 * std::numbers::pi * i / 64;
    e.emplace_back(float(100 + 40 * std::cos(t)), float(80 + 15 * std::sin(t)));
  }
  const PolarSpline s = PolarSpline::fit(e);
  for (const cv::Point2f& p : e) {
    const double th = std::atan2(p.y - s.centroid().y, p.x - s.centroid().x);
    EXPECT_NEAR(cv::norm(s.at(th) - p), 0.0, 0.5);
  }
  EXPECT_THROW(PolarSpline::fit(std::vector<cv::Point2f>{{0, 0}, {1, 1}}), std::invalid_argument);
}

TEST(Masks, NestedCurvesDisjointAsStated) {
  CurvePoints c;
  c[0] = circle({100, 100}, 80, 64);
  c[1] = circle({70, 60}, 10, 16);
  c[2] = circle({130, 60}, 10, 16);
  c[3] = circle({70, 80}, 8, 16);
  c[4] = circle({130, 80}, 8, 16);
  c[5] = circle({100, 110}, 12, 16);
  c[6] = circle({100, 150}, 20, 16);
  const Masks m = make_masks(c, {200, 200});
  cv::Mat t;
  cv::bitwise_and(m.W, m.S, t);
  EXPECT_EQ(cv::countNonZero(t), 0) << "W and S overlap";
  cv::bitwise_and(m.W, ~m.F, t);
  EXPECT_EQ(cv::countNonZero(t), 0) << "W outside F";
  cv::Mat sf, u;
  cv::bitwise_and(m.S, m.F, sf);
  cv::bitwise_or(m.W, sf, u);
  cv::bitwise_xor(u, m.F, t);
  EXPECT_EQ(cv::countNonZero(t), 0) << "W + (S within F) is not F";
  const double pi = std::numbers::pi;
  EXPECT_NEAR(cv::countNonZero(m.F), pi * 80 * 80, 0.02 * pi * 80 * 80);
  const double s_area = pi * (2 * 100 + 2 * 64 + 144 + 400);
  EXPECT_NEAR(cv::countNonZero(m.S), s_area, 0.15 * s_area);  // boundary pixels count: small circles grow
  EXPECT_NEAR(cv::countNonZero(m.W), pi * 6400 - s_area, 0.03 * pi * 6400);
}

TEST(Pca, RoundTrip) {
  std::mt19937 rng(7);
  std::normal_distribution<float> g;
  const int d = 600, n = 120, rank = 6;
  Eigen::MatrixXf a(d, rank), b(rank, n);
  for (int i = 0; i < a.size(); ++i) a.data()[i] = g(rng);
  for (int i = 0; i < b.size(); ++i) b.data()[i] = g(rng) * float(rank - i % rank);
  Eigen::MatrixXf data = a * b;
  data.colwise() += Eigen::VectorXf::Constant(d, 3.0f);
  PcaOptions o;
  o.components = rank;
  const Pca p = fit_pca(data, o);
  ASSERT_EQ(p.components(), rank);
  EXPECT_LT((p.basis.transpose() * p.basis - Eigen::MatrixXf::Identity(rank, rank)).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_NEAR(p.explained(), 1.0, 1e-4);
  const double scale = std::sqrt(double((data.colwise() - p.mean).squaredNorm()) / double(data.size()));
  EXPECT_LT(reconstruction_rmse(p, data), 1e-4 * scale);
  const Eigen::VectorXf x = data.col(17);
  EXPECT_LT((p.reconstruct(p.project(x)) - x).cwiseAbs().maxCoeff(), 1e-3 * scale);
  // Fewer components: larger error; by explained variance: the right count.
  EXPECT_GT(reconstruction_rmse(p, data, 2), 1e-2 * scale);
  PcaOptions ov;
  ov.variance = 0.999999;
  EXPECT_LE(fit_pca(data, ov).components(), rank);
}

TEST(Svr, ReproducesTrainingTargetsAndMatchesOpenCV) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  const int n = 200, d = 4;
  Eigen::MatrixXf X(n, d);
  Eigen::VectorXf y(n);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < d; ++k) X(i, k) = u(rng);
    y(i) = std::sin(2 * X(i, 0)) + X(i, 1) * X(i, 1) - 0.5f * X(i, 2);
  }
  const SvrParams p{100, 1.0, 0.01};
  const SvrFit f = train_svr(X, y, p);
  const Eigen::VectorXf pred = f.predict(X, X);
  const double rmse = std::sqrt(double((pred - y).squaredNorm()) / n);
  EXPECT_LT(rmse, 0.03) << "SVR does not reproduce its training targets";
  const Eigen::VectorXf ocv = opencv_svr_predict(X, y, p, X);
  EXPECT_LT((ocv - pred).cwiseAbs().maxCoeff(), 1e-3);

  // The bank (shared support vectors, standardised targets) gives the same kind of fit.
  Eigen::MatrixXf Y(n, 2);
  Y.col(0) = y;
  Y.col(1) = 3 * y.array() + 1;
  SvrSearch s;
  s.C = {10, 100};
  s.gamma_scaled = {2, 4};
  s.epsilon = {0.02};
  const SvrBank bank = train_svr_bank(X, Y, s);
  ASSERT_EQ(bank.components.size(), 2u);
  std::vector<float> scratch;
  double se = 0;
  for (int i = 0; i < n; ++i) {
    float out[2];
    bank.predict(X.row(i).eval().data(), out, scratch);
    se += (out[1] - Y(i, 1)) * (out[1] - Y(i, 1));
  }
  EXPECT_LT(std::sqrt(se / n), 0.1);
  EXPECT_GT(bank.components[0].cv_rmse, 0);
  EXPECT_LT(bank.components[0].cv_rmse, 0.3);
}

// Targets that all lie within epsilon of one value need no support vector: the fit is that
// constant (OpenCV's solver refuses such a problem), in a single fit and in a bank's folds.
TEST(Svr, TargetsInsideTheTubeFitAConstant) {
  const int n = 12;
  Eigen::MatrixXf X(n, 2);
  Eigen::VectorXf y(n);
  for (int i = 0; i < n; ++i) {
    X(i, 0) = float(i) / n;
    X(i, 1) = float(i % 3);
    y(i) = 0.5f + 0.01f * float(i % 2);
  }
  const SvrFit f = train_svr(X, y, SvrParams{1, 0.5, 0.1});
  EXPECT_TRUE(f.comp.sv.empty());
  const Eigen::VectorXf pred = f.predict(X, X);
  EXPECT_NEAR(pred(0), 0.505, 1e-6);
  EXPECT_NEAR(pred(n - 1), 0.505, 1e-6);

  // A bank whose standardised targets fall inside a wide tube: trained, not thrown.
  SvrSearch s;
  s.epsilon = {2.0};
  s.folds = 2;
  const SvrBank bank = train_svr_bank(X, y, s);
  ASSERT_EQ(bank.components.size(), 1u);
  std::vector<float> scratch;
  float out = 0;
  bank.predict(X.row(3).eval().data(), &out, scratch);
  EXPECT_NEAR(out, 0.505, 0.006);
}

// ---------------------------------------------------------------------------------------
// The synthetic performer: grace_hopper fitted, animated by random brow raise (FAP 31-36),
// lip corner raise (12, 13, 59, 60) and jaw (3, no wrinkle); its skin carries forehead
// furrows proportional to the brow raise and nasolabial folds proportional to the lip
// corner raise, painted on the photo (rest geometry) so they move with the mesh.

struct Synthetic {
  render::FaceModel face;
  cv::Mat photo;
  cv::Mat furrows, folds;  // CV_32F rest-geometry shading bases, 0..1
};

cv::Mat paint_furrows(const render::FaceModel& f, const cv::Mat& photo) {
  const CurvePoints c = mesh_curves(f.mesh, [&] {
    std::vector<cv::Point2f> v;
    for (const auto& mv : f.mesh.vertices) v.push_back(mv.p);
    return v;
  }());
  const Masks m = make_masks(c, {f.photo.width, f.photo.height});
  float brow_top = 1e9f, top = 1e9f, left = 1e9f, right = -1e9f;
  for (int k : {1, 2})
    for (const auto& p : c[size_t(k)]) brow_top = std::min(brow_top, p.y);
  for (const auto& p : c[0]) top = std::min(top, p.y);
  for (int k : {1, 2})
    for (const auto& p : c[size_t(k)]) left = std::min(left, p.x), right = std::max(right, p.x);
  cv::Mat out = cv::Mat::zeros(m.F.size(), CV_32F);
  // The forehead skin between the brows and the hat brim (grace_hopper wears a cap).
  const float y0 = brow_top - 0.5f * (brow_top - top), y1 = brow_top - 0.04f * (brow_top - top);
  const float period = (y1 - y0) / 3.0f;
  cv::Mat gray;
  cv::cvtColor(photo, gray, cv::COLOR_BGR2GRAY);
  for (int y = int(y0); y <= int(y1); ++y)
    for (int x = int(left); x <= int(right); ++x) {
      if (!m.W.at<uchar>(y, x) || gray.at<uchar>(y, x) < 90) continue;
      const float t = (float(y) - y0) / (y1 - y0), s = (float(x) - left) / (right - left);
      const float win = std::sin(float(std::numbers::pi) * t) * std::sin(float(std::numbers::pi) * s);
      out.at<float>(y, x) = win * 0.5f * (1 - std::cos(2 * float(std::numbers::pi) * (float(y) - y0) / period));
    }
  return out;
}

cv::Mat paint_folds(const render::FaceModel& f) {
  cv::Mat out = cv::Mat::zeros(f.photo.height, f.photo.width, CV_32F);
  const auto& v = f.mesh.vertices;
  const auto& nose = f.mesh.curves.at("nose");
  const auto& mouth = f.mesh.curves.at("mouth");
  auto extreme = [&](const std::vector<int>& idx, bool right) {
    cv::Point2f best = v[size_t(idx[0])].p;
    for (int i : idx)
      if (right ? v[size_t(i)].p.x > best.x : v[size_t(i)].p.x < best.x) best = v[size_t(i)].p;
    return best;
  };
  const float mw = extreme(mouth, true).x - extreme(mouth, false).x;
  for (bool right : {false, true}) {
    const float side = right ? 1.f : -1.f;
    const cv::Point2f a = extreme(nose, right) + cv::Point2f(side * 0.08f * mw, 0);
    const cv::Point2f b = extreme(mouth, right) + cv::Point2f(side * 0.18f * mw, 0.1f * mw);
    const float sig = 0.05f * mw;
    const cv::Rect box = cv::Rect(cv::Point(int(std::min(a.x, b.x) - 4 * sig), int(a.y - 4 * sig)),
                                  cv::Point(int(std::max(a.x, b.x) + 4 * sig), int(b.y + 4 * sig))) &
                         cv::Rect(0, 0, out.cols, out.rows);
    const cv::Point2f ab = b - a;
    const float l2 = ab.dot(ab);
    for (int y = box.y; y < box.br().y; ++y)
      for (int x = box.x; x < box.br().x; ++x) {
        const cv::Point2f p{float(x), float(y)};
        const float t = std::clamp((p - a).dot(ab) / l2, 0.f, 1.f);
        const float d = float(cv::norm(p - (a + t * ab)));
        const float w = std::sin(float(std::numbers::pi) * (0.1f + 0.8f * t));
        out.at<float>(y, x) = std::max(out.at<float>(y, x), w * std::exp(-d * d / (2 * sig * sig)));
      }
  }
  return out;
}

struct SynthFrame {
  double b, s, j;
  fap::Frame faps;
};

SynthFrame synth_frame(double b, double s, double j, int64_t number) {
  SynthFrame f{b, s, j, {}};
  f.faps.number = number;
  for (int k = 1; k <= fap::kNumFaps; ++k) f.faps.set(k, 0);
  for (int k = 31; k <= 36; ++k) f.faps.set(k, 220 * b);
  for (int k : {12, 13, 59, 60}) f.faps.set(k, 160 * s);
  f.faps.set(3, 250 * j);
  f.faps = fap::expand_high_level(f.faps);
  return f;
}

cv::Mat truth_shading(const Synthetic& sy, double b, double s) {
  cv::Mat t = 1.0 - 0.3 * b * sy.furrows - 0.35 * s * sy.folds;
  return t;
}

struct SyntheticRun;

class SyntheticPerformer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!data::find(data::Item::DefaultFace) || !data::find(data::Item::DlibLandmarks)) return;
    sy_ = new Synthetic;
    sy_->face = render::default_face();
    sy_->photo = render::read_image_bgr8(sy_->face.photo.path);
    sy_->furrows = paint_furrows(sy_->face, sy_->photo);
    sy_->folds = paint_folds(sy_->face);
  }
  static void TearDownTestSuite() {
    delete sy_;
    sy_ = nullptr;
  }
  void SetUp() override {
    if (!sy_) GTEST_SKIP() << "grace_hopper.jpg or dlib's model not installed (scripts/setup)";
  }
  // Renders frame f: the photo shaded by the truth, warped by the deformed mesh.
  cv::Mat render(const SynthFrame& f, std::vector<cv::Point2f>* deformed = nullptr, bool shade = true) {
    if (!deformer_) {
      // The performer's mesh moves with the FAPs at motion_ of their nominal size, so that the
      // wrinkle shading (a function of the full FAP values) dominates its ratio images.
      render::FaceModel moving = sy_->face;
      moving.fapu.es *= motion_;
      moving.fapu.ens *= motion_;
      moving.fapu.mns *= motion_;
      moving.fapu.mw *= motion_;
      moving.fapu.irisd *= motion_;
      deformer_ = std::make_unique<render::Deformer>(moving);
      shaded_ = sy_->photo.clone();
      comp_ = std::make_unique<render::Compositor>(sy_->face, shaded_, 1);
    }
    cv::Mat t = shade ? truth_shading(*sy_, f.b, f.s) : cv::Mat(sy_->photo.size(), CV_32F, cv::Scalar(1));
    std::vector<cv::Mat> ch;
    cv::split(flat_ ? cv::Mat(sy_->photo.size(), CV_8UC3, cv::Scalar::all(160)) : sy_->photo, ch);
    for (cv::Mat& c : ch) {
      cv::Mat fc;
      c.convertTo(fc, CV_32F);
      fc = fc.mul(t);
      fc.convertTo(c, CV_8U);
    }
    cv::Mat merged;
    cv::merge(ch, merged);
    merged.copyTo(shaded_);  // same buffer: the compositor holds a reference
    std::vector<cv::Point2f> d;
    deformer_->deform(f.faps, d);
    cv::Mat out;
    comp_->render(d, f.faps, out);
    if (deformed) *deformed = d;
    return out;
  }
  SyntheticRun train(const RatioOptions& ratio);
  static Synthetic* sy_;
  // The performer's mesh moves by this fraction of the FAPs (the shading always follows the
  // full FAPs). 0.02 moves the brows by about a quarter of a pixel: corr(predicted, truth)
  // is 0.945 there, 0.92 at 0.05, 0.54 under the full motion, where the texture's shift
  // dominates (see below).
  double motion_ = 0.02;
  bool flat_ = false;  // render a flat grey photo (the shading alone)
  std::unique_ptr<render::Deformer> deformer_;
  std::unique_ptr<render::Compositor> comp_;
  cv::Mat shaded_;
};
Synthetic* SyntheticPerformer::sy_ = nullptr;

// One synthetic training run: 120 random frames, then 25 held-out FAP vectors whose
// predicted FERI is compared with the known truth (the shading, in the canonical frame) and
// with the FERI extracted from the rendered frame.
struct SyntheticRun {
  WrinkleModel model;
  double c_truth = 0, c_extracted = 0;
  double c_eri = 0;  // the rigid ERI with the renderer's own mesh against the truth (no model)
};

// The extraction's name, for messages and debug images.
const char* extraction_name(const RatioOptions& r) {
  return !r.align ? "stabilised" : r.flow_iterations > 0 ? "curves_flow" : "curves";
}

SyntheticRun SyntheticPerformer::train(const RatioOptions& ratio) {
  const render::FaceModel& face = sy_->face;
  std::vector<cv::Point2f> rest;
  for (const auto& v : face.mesh.vertices) rest.push_back(v.p);
  const cv::Mat ref = render(synth_frame(0, 0, 0, 0));
  TrainOptions to;
  to.ratio = ratio;
  to.svr.C = {1, 10};
  to.svr.gamma_scaled = {0.5, 2};
  to.svr.epsilon = {0.05};
  to.pca.components = 8;
  WrinkleTrainer trainer(ref, mesh_curves(face.mesh, rest), face.mesh, to);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  const cv::Matx23d identity(1, 0, 0, 0, 1, 0);
  for (int i = 0; i < 120; ++i) {
    const SynthFrame f = synth_frame(u(rng), u(rng), u(rng), i + 1);
    std::vector<cv::Point2f> d;
    const cv::Mat img = render(f, &d);
    trainer.add(img, identity, mesh_curves(face.mesh, d), d, f.faps);
  }
  SyntheticRun run{trainer.finish()};
  const WrinkleModel& model = run.model;
  std::printf("synthetic (motion %.2f, %s): explained %.4f, PCA rms FERI %.5f vs ERI %.5f, SVR CV rms %.4f (relative %.3f)\n",
              motion_, extraction_name(ratio), model.info.explained,
              model.info.pca_rmse_feri, model.info.pca_rmse_eri, model.info.cv_rmse, model.info.cv_relative);

  const cv::Matx23d canon = trainer.extractor().to_canonical();
  std::vector<float> pred, truth, extracted, eri;
  for (int i = 0; i < 25; ++i) {
    const SynthFrame f = synth_frame(u(rng), u(rng), u(rng), 1000 + i);
    const cv::Mat R = model.predict_ratio(f.faps);
    std::vector<cv::Point2f> d;
    const cv::Mat img = render(f, &d);
    cv::Mat T, E;
    cv::warpAffine(truth_shading(*sy_, f.b, f.s), T, cv::Mat(canon), model.canonical, cv::INTER_AREA, cv::BORDER_REPLICATE);
    trainer.extractor().feri(img, identity, mesh_curves(face.mesh, d), E);
    cv::Mat X;
    trainer.extractor().eri(img, identity, d, X);
    if (i == 0 && std::getenv("FERI_TEST_DEBUG")) {  // ratio images as PNG (0.5..1.5)
      const std::string tag = std::string("/tmp/feri_dbg_") + extraction_name(ratio) + "_";
      cv::imwrite(tag + "img.png", img);
      cv::imwrite(tag + "pred.png", (R - 0.5) * 255);
      cv::imwrite(tag + "truth.png", (T - 0.5) * 255);
      cv::imwrite(tag + "ext.png", (E - 0.5) * 255);
    }
    const Eigen::VectorXf rp = model.vectorise(R), tp = model.vectorise(T), ep = model.vectorise(E), xp = model.vectorise(X);
    eri.insert(eri.end(), xp.data(), xp.data() + xp.size());
    pred.insert(pred.end(), rp.data(), rp.data() + rp.size());
    truth.insert(truth.end(), tp.data(), tp.data() + tp.size());
    extracted.insert(extracted.end(), ep.data(), ep.data() + ep.size());
  }
  const auto vec = [](std::vector<float>& v) { return Eigen::Map<Eigen::VectorXf>(v.data(), Eigen::Index(v.size())); };
  run.c_truth = correlation(vec(pred), vec(truth));
  run.c_extracted = correlation(vec(pred), vec(extracted));
  run.c_eri = correlation(vec(eri), vec(truth));
  std::printf("synthetic held-out: corr(predicted, truth) = %.4f, corr(predicted, extracted) = %.4f; extracted FERI vs truth %.4f, "
              "exact-mesh ERI vs truth %.4f (dark guard %.1f)\n",
              run.c_truth, run.c_extracted, correlation(vec(extracted), vec(truth)), run.c_eri, trainer.extractor().dark_guard());
  return run;
}

TEST_F(SyntheticPerformer, PredictedFeriMatchesTruthOnHeldOutFaps) {
  const render::FaceModel& face = sy_->face;
  SyntheticRun run = train({});
  EXPECT_EQ(run.model.components(), 8);
  EXPECT_GT(run.model.info.explained, 0.9);
  EXPECT_GE(run.c_truth, 0.9);
  EXPECT_GE(run.c_extracted, 0.9);

  // The model file round trip gives the same predictions.
  const WrinkleModel back = parse_model(serialise_model(run.model), "memory");
  const SynthFrame f = synth_frame(0.7, 0.4, 0.2, 5000);
  cv::Mat a = run.model.predict_ratio(f.faps), b = back.predict_ratio(f.faps);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);

  // The eyelids are no input (TrainOptions::ignored_faps): a blink leaves the wrinkles as
  // they are, while the brows, an input, change them.
  SynthFrame blink = f, brows = f;
  for (int k = 19; k <= 22; ++k) blink.faps.set(k, 900);
  brows.faps.set(31, 0);
  EXPECT_EQ(cv::norm(a, run.model.predict_ratio(blink.faps), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, run.model.predict_ratio(brows.faps), cv::NORM_INF), 0.01);

  // The layer in the render path: a geometry-only render times the layer approaches the
  // true shaded render in the wrinkle region.
  auto shared = std::make_shared<const WrinkleModel>(std::move(run.model));
  WrinkleLayer layer(shared, face, {});
  std::vector<cv::Point2f> d;
  const cv::Mat with_truth = render(f, &d, true);
  cv::Mat plain = render(f, &d, false);
  const cv::Mat geometry = plain.clone();
  layer.apply(plain, d, f.faps);
  cv::Mat w;
  wrinkle_mask(mesh_curves(face.mesh, d), plain.size(), {0, 0, plain.cols, plain.rows}, w);
  cv::Mat g1, g2, g3;
  cv::cvtColor(with_truth, g1, cv::COLOR_BGR2GRAY);
  cv::cvtColor(geometry, g2, cv::COLOR_BGR2GRAY);
  cv::cvtColor(plain, g3, cv::COLOR_BGR2GRAY);
  const double e_geo = cv::norm(g1, g2, cv::NORM_L2, w), e_wr = cv::norm(g1, g3, cv::NORM_L2, w);
  std::printf("synthetic render: wrinkle-region L2 to truth: geometry only %.1f, with wrinkles %.1f\n", e_geo, e_wr);
  EXPECT_LT(e_wr, 0.5 * e_geo);
}

// Under the full motion of the FAPs, the FERI is limited by how well the frame is aligned to
// the reference: on this grainy, wrinkled photo a texture shift of a few tenths of a pixel
// is as strong as the shading. So the guards are relative: the curves align much better
// than stabilisation alone, and the flow adds to the curves. The rigid ERI with the
// renderer's own mesh has no alignment error, so it must reach the truth as extracted:
// what it misses is the extraction's own sampling (the frame sampled once, through the
// mesh, in its own geometry) or its dark guard.
TEST_F(SyntheticPerformer, AlignmentUnderFullMotion) {
  motion_ = 1.0;
  const SyntheticRun flow = train({});
  EXPECT_GE(flow.c_eri, 0.9) << "the exact-mesh ERI: the extraction's sampling or dark guard";
  RatioOptions curves;
  curves.flow_iterations = 0;
  const double curves_only = train(curves).c_truth;
  RatioOptions stabilised;
  stabilised.align = false;
  const double unaligned = train(stabilised).c_truth;
  EXPECT_GT(flow.c_truth, 1.5 * curves_only);
  EXPECT_GT(curves_only, 2 * unaligned);
}

// The extraction's geometry is the renderer's: with the shading on a flat photo (no texture
// to misalign), the exact-mesh ERI and the curve-aligned FERI are the truth.
TEST_F(SyntheticPerformer, ShadingAloneIsExtractedExactly) {
  motion_ = 1.0;
  flat_ = true;
  const render::FaceModel& face = sy_->face;
  std::vector<cv::Point2f> rest;
  for (const auto& v : face.mesh.vertices) rest.push_back(v.p);
  std::vector<render::Tri> tris;
  for (const auto& t : face.mesh.triangles) tris.push_back(t.v);
  const RatioExtractor ex(render(synth_frame(0, 0, 0, 0)), mesh_curves(face.mesh, rest), rest, tris);
  const cv::Matx23d identity(1, 0, 0, 0, 1, 0);
  const SynthFrame f = synth_frame(0.9, 0.8, 0.5, 1);
  std::vector<cv::Point2f> d;
  const cv::Mat img = render(f, &d);
  // The truth low-passed as the extraction filters both frames: on a flat photo the ratio of
  // the two low-passed images is exactly the low-passed shading.
  const cv::Matx23d c = ex.to_canonical();
  cv::Mat T, E, X;
  cv::GaussianBlur(truth_shading(*sy_, f.b, f.s), T, {0, 0}, ex.options().prefilter / std::sqrt(c(0, 0) * c(1, 1)));
  cv::warpAffine(T, T, cv::Mat(c), ex.options().canonical, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  ex.feri(img, identity, mesh_curves(face.mesh, d), E);
  ex.eri(img, identity, d, X);
  const cv::Mat& W = ex.reference_masks().W;
  auto vec = [&](const cv::Mat& m) {
    std::vector<float> v;
    for (int y = 0; y < W.rows; ++y)
      for (int x = 0; x < W.cols; ++x)
        if (W.at<uchar>(y, x)) v.push_back(m.at<float>(y, x));
    return Eigen::Map<Eigen::VectorXf>(v.data(), Eigen::Index(v.size())).eval();
  };
  const double ce = correlation(vec(X), vec(T)), cf = correlation(vec(E), vec(T));
  std::printf("flat photo: exact-mesh ERI vs truth %.4f, FERI %.4f\n", ce, cf);
  EXPECT_GE(ce, 0.99);
  EXPECT_GE(cf, 0.93);  // 0.967: the spline between the curves misses the mesh's motion
}

TEST(ModelFile, CorruptedAndTruncatedAreClearErrors) {
  WrinkleModel m;
  m.canonical = {16, 16};
  m.mesh = {{1, 1}, {10, 1}, {1, 10}};
  m.triangles = {{0, 1, 2}};
  m.pixels = {17, 18, 19, 33};
  m.mean = Eigen::VectorXf::Ones(4);
  m.basis = Eigen::MatrixXf::Identity(4, 2);
  m.variances = Eigen::VectorXf::Ones(2);
  m.svr.sv = decltype(m.svr.sv)::Zero(1, kFapDims);
  for (int c = 0; c < 2; ++c) {
    SvrComponent s;
    s.sv = {0};
    s.alpha = {0.5f};
    m.svr.components.push_back(s);
  }
  m.info.source = "unit";
  const std::string good = serialise_model(m);
  const WrinkleModel back = parse_model(good, "good.feri");
  EXPECT_EQ(back.pixels, m.pixels);
  EXPECT_EQ(back.components(), 2);
  EXPECT_EQ(back.info.source, "unit");
  EXPECT_EQ(back.info.extraction, kFeriExtraction);

  auto message = [](const std::string& bytes) {
    try {
      parse_model(bytes, "bad.feri");
    } catch (const ModelError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  for (size_t cut : {size_t(0), size_t(5), size_t(20), good.size() / 2, good.size() - 1}) {
    const std::string msg = message(good.substr(0, cut));
    EXPECT_NE(msg.find("bad.feri"), std::string::npos) << msg;
    EXPECT_TRUE(msg.find("truncated") != std::string::npos || msg.find("magic") != std::string::npos) << cut << ": " << msg;
  }
  for (size_t pos : {size_t(30), good.size() / 2, good.size() - 12}) {
    std::string bad = good;
    bad[pos] = char(bad[pos] ^ 0x5a);
    const std::string msg = message(bad);
    EXPECT_NE(msg.find("bad.feri"), std::string::npos) << msg;
    EXPECT_NE(msg.find("corrupt"), std::string::npos) << pos << ": " << msg;
  }
  EXPECT_NE(message("hello").find("magic"), std::string::npos);
  EXPECT_THROW(load_model("/nonexistent/model.feri"), ModelError);

  // A header that declares more than the data holds, with a valid checksum (a buggy writer,
  // a crafted file): a clear error, not an allocation of what it declares.
  // The layout (spec/feri-model.md): magic (8), version (4), header length (8), header,
  // data length and data, checksum (8).
  auto with_header = [&](const char* key, const nlohmann::json& value) {
    uint64_t hl;
    std::memcpy(&hl, good.data() + 12, sizeof hl);
    nlohmann::json h = nlohmann::json::parse(good.substr(20, hl));
    h[key] = value;
    const std::string text = h.dump();
    std::string out = good.substr(0, 12);
    const uint64_t n = text.size();
    out.append(reinterpret_cast<const char*>(&n), sizeof n);
    out += text;
    out += good.substr(20 + hl, good.size() - 8 - (20 + hl));
    const uint64_t sum = model_checksum(out);
    out.append(reinterpret_cast<const char*>(&sum), sizeof sum);
    return out;
  };
  for (const char* key : {"vertices", "triangles", "pixels", "support_vectors"}) {
    const std::string msg = message(with_header(key, int64_t(1) << 40));
    EXPECT_TRUE(msg.find("truncated") != std::string::npos || msg.find("inconsistent") != std::string::npos) << key << ": " << msg;
  }
  // A float beyond the range of the type it is read as (undefined behaviour in the cast,
  // found by fuzz_wrinkle_model): refused before it is read.
  for (const auto& [key, value] : {std::pair<const char*, nlohmann::json>{"canonical", {1.6e17, 64}},
                                   {"components", 1e300}, {"fap_mean", std::vector<double>(68, -1e39)}}) {
    const std::string msg = message(with_header(key, value));
    EXPECT_NE(msg.find("bad.feri"), std::string::npos) << msg;
    EXPECT_NE(msg.find("number out of range"), std::string::npos) << key << ": " << msg;
  }
}

}  // namespace
