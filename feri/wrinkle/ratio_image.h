// Ratio images of a performer's expressive frames to their neutral (reference) frame.
//
// Canonical frame: every ratio image is stored at a fixed canonical resolution
// (kCanonicalSize, 128 x 160 pixels, x right, y down) in the reference frame's geometry: the
// reference face outline's bounding box scaled uniformly (kCanonicalMargin pixels of margin)
// and centred. The reference mesh mapped into it is the canonical mesh.
//
// FERI (flexible expression ratio image): the frame is stabilised to the reference pose by
// a similarity, then aligned to the reference by the seven curves alone (no mesh): each
// curve's polar spline is sampled at the same angles in both frames and a thin-plate spline
// through those points carries every reference pixel to where that skin is in the frame.
// The curves say nothing about the skin between them, so a
// smooth optical flow between the reference's luminance and the frame's, aligned by the
// curves, refines the alignment (Farneback, smoothed over W_R with a Gaussian of flow_sigma
// canonical pixels so that it follows the texture's shift, not the wrinkles, which a flow at
// the reference's full resolution takes for motion). Its luminance Y_E there
// is divided by the reference's Y_R on W_E intersected with W_R (the wrinkle regions of both
// frames, from their own curves), and R = 1 elsewhere. Dark pixels (either luminance below
// the dark guard) give 1, and R is clamped to [min_ratio, max_ratio]. Without the
// alignment, skin that moves (the forehead with the brows, the cheeks with the lip corners)
// shows its texture's shift instead of wrinkles.
// Sampling: the frame's luminance is pulled back onto the reference's own pixels (full
// resolution, one bilinear sample each, through the alignment or the mesh), then low-passed
// and shrunk into the canonical frame exactly as the reference was. The filter thus covers
// the same skin in both: filtered in the frame's geometry, skin that the expression
// stretches or compresses (the forehead under raised brows) is blurred more or less than in
// the reference, and its texture shows in R.
// ERI (Liu, Shan and Zhang 2001, the rigid baseline): the frame is warped onto the reference
// mesh triangle by triangle and divided by the reference on W_R.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "feri/wrinkle/masks.h"
#include "feri/wrinkle/mesh_map.h"
#include "render/warp.h"

namespace feri {

constexpr int kCanonicalWidth = 128, kCanonicalHeight = 160, kCanonicalMargin = 4;

struct RatioOptions {
  cv::Size canonical{kCanonicalWidth, kCanonicalHeight};
  // The dark guard: a pixel gives ratio 1 when either luminance (0..255) is below
  // max(dark, dark_relative * the reference's median luminance on W_R).
  float dark = 10.0f;
  float dark_relative = 0.25f;
  float min_ratio = 0.4f, max_ratio = 1.6f;
  int feature_margin = 1;  // canonical pixels by which the feature regions S grow
  int outline_margin = 3;  // canonical pixels by which F shrinks (the silhouette edge moves with yaw)
  bool align = true;       // FERI: align by the curves (false: the stabilised frame as it is)
  // The flow refinement of the curve alignment: iterations (0: the curves only), the flow's
  // smoothing and that of the shading estimate put onto the reference, canonical pixels.
  int flow_iterations = 3;
  double flow_sigma = 4.0, flow_shading_sigma = 1.5;
  // The low-pass applied to both luminances before they are shrunk into the canonical frame,
  // canonical pixels: beyond anti-aliasing, it takes out the texture's finest grain, which
  // the renderer's or the camera's resampling changes from frame to frame (R is smoothed by
  // WrinkleOptions::sigma where it is used).
  double prefilter = 1.0;
};

// The similarity taking reference image pixels into the canonical image: the outline's
// bounding box fitted into `size` with `margin` pixels, centred.
cv::Matx23d canonical_transform(const CurvePoints& reference_curves, cv::Size size, int margin = kCanonicalMargin);
cv::Matx23d compose(const cv::Matx23d& second, const cv::Matx23d& first);  // second after first
cv::Point2f apply(const cv::Matx23d& m, cv::Point2f p);
cv::Matx23d invert(const cv::Matx23d& m);  // the inverse affine map

class RatioExtractor {
 public:
  // The reference (neutral) frame: its BGR image, its seven curves and its mesh vertices
  // (image pixels) with the template's triangles.
  RatioExtractor(const cv::Mat& reference_bgr, const CurvePoints& reference_curves,
                 std::vector<cv::Point2f> reference_mesh, std::vector<render::Tri> triangles,
                 const RatioOptions& options = {});

  // FERI of a frame. to_reference maps the frame's pixels into the reference pose; curves
  // are the frame's own (frame pixels). R: CV_32F of the canonical size.
  void feri(const cv::Mat& bgr, const cv::Matx23d& to_reference, const CurvePoints& curves, cv::Mat& R) const;
  // ERI of a frame: mesh is the frame's mesh (frame pixels, template topology).
  void eri(const cv::Mat& bgr, const cv::Matx23d& to_reference, std::span<const cv::Point2f> mesh, cv::Mat& R) const;

  const RatioOptions& options() const { return opt_; }
  const cv::Matx23d& to_canonical() const { return canon_; }        // reference pixels -> canonical
  const std::vector<cv::Point2f>& canonical_mesh() const { return mesh_c_; }
  const std::vector<render::Tri>& triangles() const { return tris_; }
  const Masks& reference_masks() const { return masks_r_; }         // canonical
  const cv::Mat& reference_luma() const { return luma_r_; }         // canonical, CV_32F 0..255
  float dark_guard() const { return dark_; }

  // The FERI alignment: for every canonical pixel, where its skin is in the frame's
  // canonical coordinates (qx, qy: CV_32F of the canonical size). canonical_curves: the
  // frame's curves in those coordinates; gray: its luminance (CV_32F, frame pixels); minv:
  // its canonical coordinates to its pixels.
  void align(const CurvePoints& canonical_curves, const cv::Mat& gray, const cv::Matx23d& minv, cv::Mat& qx,
             cv::Mat& qy) const;

 private:
  RatioOptions opt_;
  float dark_ = 0;
  // The curve alignment: the reference control points, the thin-plate system's inverse and
  // every canonical pixel's kernel row (pixels x (controls + 3)), all fixed by the
  // reference; the flow's weight (W_R) and its Gaussian (the normalisation).
  std::vector<cv::Point2f> controls_r_;
  Eigen::MatrixXf solve_, rows_;
  cv::Matx23d canon_;
  // The reference pixels the canonical frame draws on (the outline's box and the filter's
  // reach), the map from them into the canonical frame and the low-pass there (pixels).
  cv::Rect roi_;
  cv::Matx23d roi_to_canon_;
  double sigma_ = 0;
  void shrink(const cv::Mat& roi_luma, cv::Mat& canonical_luma) const;  // low-pass, into the canonical frame
  // The frame's luminance at the canonical pixels, sampled as the reference's was (see the
  // top): map_x/map_y give each pixel of roi_ its place in the frame (frame pixels).
  void pull_back(const cv::Mat& gray, const cv::Mat& map_x, const cv::Mat& map_y, cv::Mat& luma) const;
  template <class InFrame>
  void divide(const cv::Mat& frame_luma, InFrame&& in_frame, cv::Mat& R) const;
  std::vector<cv::Point2f> mesh_c_, mesh_roi_;  // the reference mesh, canonical and roi_ pixels
  std::vector<render::Tri> tris_;
  Masks masks_r_;
  cv::Mat luma_r_, flow_weight_, flow_norm_;
};

}  // namespace feri
