// The wrinkling mechanism in the render path: per frame, predict the Eigen FERI
// coefficients from the frame's FAPs, rebuild R on the model's canonical mesh, smooth it
// with a Gaussian, map it piecewise-affinely from the canonical mesh onto the target face's
// deformed mesh (the same template topology) and multiply it onto the rendered frame inside
// the target's wrinkle region W (from the deformed mesh's seven curves).
//
// What does not change per frame is done once per target: the smoothing is linear, so the
// mean and the eigen FERIs are smoothed at construction and a frame's smoothed R is one
// matrix-vector product on the pixels the smoothing reaches; the SVR bank is laid out for
// prediction (SvrPredictor); only triangles whose canonical footprint reaches those pixels
// are mapped. tests/wrinkle/test_wrinkle_layer.cpp holds the straightforward version and the
// tolerance between the two.
#pragma once

#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "feri/wrinkle/wrinkle_model.h"
#include "render/composite.h"
#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri {

struct WrinkleOptions {
  // Gaussian smoothing of R, canonical pixels (0: none). Half a pixel: the creases are a
  // pixel or two wide in the canonical frame, and more smoothing takes from the wrinkle
  // region's SSIM on held-out frames more than it takes out of the prediction's noise.
  double sigma = 0.5;
  float strength = 1.0f;  // R^strength (1: as learnt)
  bool mean_only = false;  // ablation: the mean FERI for every frame (no SVR), for evaluation
  // Threads per apply(), the caller's included (0: hardware concurrency). 1 by default: on
  // the 2-core bench machine, waking a helper per frame cost more than it saved (BM_Render/1
  // vs /2 in tests/bench/bench_feri.cpp).
  int threads = 1;
  // The render path's per-frame loops in AVX2 where the CPU has it (runtime check); false:
  // the baseline (SSE2) loops, which tests and benchmarks compare with.
  bool avx2 = true;
};

class WrinkleLayer {
 public:
  ~WrinkleLayer();
  // model is shared between faces (transfer: one model, several targets in sync).
  WrinkleLayer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target, const WrinkleOptions& options = {});

  // Multiplies the wrinkles for frame f (resolved, FAP 1/2 expanded) into bgr (CV_8UC3).
  void apply(cv::Mat& bgr, const std::vector<cv::Point2f>& deformed, const fap::Frame& f);
  // The smoothed canonical ratio image of the last apply() (CV_32F).
  const cv::Mat& last_ratio() const { return r_; }
  render::Layer layer();  // a Layer for render::Compositor::add_layer (shares this object's state)

  // The render path: the wrinkles of frame f multiplied onto the target's photo inside its
  // rest wrinkle region, written into `source` (every pixel of that region, each frame),
  // before the warp carries them with the skin. The same map as apply()'s (canonical mesh to
  // rest mesh, then rest to deformed, per triangle) at a fraction of its cost: the region
  // and each pixel's place in R are fixed per target, so a frame is one gather and multiply.
  void apply_to_photo(const cv::Mat& photo, cv::Mat& source, const fap::Frame& f);
  render::SourceLayer source_layer();  // for render::Compositor::add_source_layer
  // The same with a given canonical ratio image (CV_32F, smoothed here as predicted ones
  // are) instead of the model's prediction: the evaluation's oracles.
  void apply_ratio_to_photo(const cv::Mat& photo, cv::Mat& source, const cv::Mat& R);

 private:
  // The constructor's stages, in order.
  void smooth_components();
  void select_triangles();
  void prepare_masks();
  void prepare_photo(const render::FaceModel& target);
  void ratio(const fap::Frame& f);                                        // r_ for frame f
  void check_photo(const cv::Mat& photo, const cv::Mat& source) const;
  void multiply_photo(const cv::Mat& photo, cv::Mat& source);             // r_ into the photo's rest W
  cv::Rect region(const std::vector<cv::Point2f>& deformed, cv::Size image);  // w_ inside the returned box
  // Multiplies R into the pixels of W (box: w_'s place in the frame) on the rows of `rows`.
  void multiply(cv::Mat& bgr, const std::vector<cv::Point2f>& deformed, cv::Rect box, cv::Rect rows) const;

  std::unique_ptr<render::TaskPool> pool_;
  std::shared_ptr<const WrinkleModel> model_;
  const render::Mesh* mesh_;
  WrinkleOptions opt_;
  std::vector<render::Tri> tris_;  // triangles of the model that carry wrinkles
  std::vector<char> tri_inside_;   // per tris_: its canonical footprint is inside R (bilinear needs no clamping)
  // The smoothing is linear, so it is applied once here to the mean and the eigen FERIs:
  // smoothed R = base_ + basis_ * c on the canonical pixels support_ (every pixel the
  // smoothing reaches from the model's pixels); elsewhere R is constant (the image r_ holds it).
  std::vector<int> support_;
  Eigen::VectorXf base_, values_;
  Eigen::MatrixXf basis_;
  SvrPredictor svr_;
  std::vector<float> coef_;
  std::vector<std::vector<int>> curve_vertices_;  // the seven curves' vertex indices (render::kCurves order)
  std::vector<double> cos_, sin_;                 // the mask polygons' sample angles
  CurvePoints curves_;
  std::vector<cv::Point> poly_;
  cv::Mat r_, w_;  // w_: the wrinkle region inside the last box (box-sized)
  // apply_to_photo's fixed work: the rest W as runs of consecutive photo pixels, and each
  // pixel's place in R (clamped to R as sample_bilinear clamps).
  struct PhotoRun {
    int start, count;  // first pixel (y * photo width + x) and the run's length
    size_t first;      // the first pixel's index in photo_u_ and photo_v_
  };
  std::vector<PhotoRun> photo_runs_;
  std::vector<float> photo_u_, photo_v_;
  std::vector<size_t> photo_parts_;  // part k (one per thread) is runs [photo_parts_[k], photo_parts_[k + 1])
  bool avx2_ = false;  // opt_.avx2 and the CPU has AVX2
  cv::Size photo_size_;
};

// Convenience: a layer owning its WrinkleLayer.
render::Layer make_wrinkle_layer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target,
                                 const WrinkleOptions& options = {});
// The same for the render path (WrinkleLayer::apply_to_photo).
render::SourceLayer make_wrinkle_source_layer(std::shared_ptr<const WrinkleModel> model, const render::FaceModel& target,
                                              const WrinkleOptions& options = {});

}  // namespace feri

namespace feri {
// The model a `--feri` option names: a model file, or "default" (default_wrinkle_model,
// trained on first use). detector() is called only when training is needed.
std::shared_ptr<const WrinkleModel> wrinkle_model_option(const std::string& name,
                                                         const std::function<const render::LandmarkDetector&()>& detector);
}  // namespace feri
