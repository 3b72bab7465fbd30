// The wrinkle model's trainer: ratio images of the training frames against the reference
// (neutral) frame, their PCA (Eigen FERIs), and a cross-validated SVR per component.
#pragma once

#include <Eigen/Dense>
#include <functional>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "fap/fap.h"
#include "feri/wrinkle/masks.h"
#include "feri/wrinkle/pca.h"
#include "feri/wrinkle/ratio_image.h"
#include "feri/wrinkle/svr.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/face_model.h"

namespace feri {

struct TrainOptions {
  RatioOptions ratio;
  PcaOptions pca;
  SvrSearch svr;
  bool eri_baseline = true;  // also extract the rigid ERIs and compare PCA errors
  // The ratio images through the render's own mesh for each frame's FAPs (add()'s mesh),
  // instead of the curve alignment: R then holds what the render needs to look like the
  // frame where the render puts the skin, including the texture's shift that the
  // deformation does not follow (model alignment "render").
  bool render_mesh = false;
  // FAPs left out of the SVR's inputs, where the tracked values vary a lot for reasons that
  // move nothing in the wrinkle region, yet as a part of the RBF distance make frames look
  // like neighbours that are not: the eyelids (19-22), mostly blinks, and the wrinkle region
  // leaves the eyes out; shift_jaw (15), mostly the head's turn read in the jaw line.
  std::vector<int> ignored_faps{15, 19, 20, 21, 22};
};

class WrinkleTrainer {
 public:
  // The reference (neutral) frame: image, its curves, and its fitted mesh (template topology).
  WrinkleTrainer(const cv::Mat& reference_bgr, const CurvePoints& reference_curves, const render::Mesh& reference_mesh,
                 const TrainOptions& options = {});
  // One training frame: image, its similarity to the reference pose, its curves and mesh
  // (frame pixels; the mesh may be empty when eri_baseline is off) and its resolved,
  // FAP 1/2-expanded FAPs.
  void add(const cv::Mat& bgr, const cv::Matx23d& to_reference, const CurvePoints& curves,
           std::span<const cv::Point2f> mesh, const fap::Frame& expanded);
  int frames() const { return int(feri_.size()); }
  const RatioExtractor& extractor() const { return ex_; }
  // PCA, cross-validated SVR; info's source/frames fields are the caller's to fill.
  WrinkleModel finish(const std::function<void(int, int)>& svr_progress = {});

 private:
  TrainOptions opt_;
  RatioExtractor ex_;
  std::vector<cv::Point2f> mesh_c_;
  std::vector<render::Tri> skin_;
  std::vector<int> pixels_;
  std::vector<Eigen::VectorXf> feri_, eri_;
  std::vector<FapVector> x_;
};

}  // namespace feri
