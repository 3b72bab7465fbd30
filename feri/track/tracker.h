// The frame-by-frame tracker: pyramidal Lucas-Kanade flow of the landmarks and of dense
// points along the seven edge curves, fused with dlib's 68 landmarks
// (render::LandmarkDetector), which correct the flow's drift; the inner lip points moved to
// the lips' colour edges (refine_inner_lips), the outer lips' middles to theirs against the
// skin (TrackOptions::lip_edges); the outer lips between their corners' sides
// and the eyelids also flow from the key frame (the frame of the last detection), which
// carries no drift, the lids' windows on the lid rather than across its edge, the upper lids'
// less the brows' lift (lid_windows.h); the curve
// points pulled back to the curves derived from the landmarks; a one-euro filter on the
// landmarks. The face is detected (dlib HOG) on the first frame and again whenever tracking
// is lost; once a second a detection around the tracked face verifies it.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <vector>

#include "fap/fap.h"
#include "feri/track/head_pose.h"
#include "feri/track/one_euro.h"
#include "render/curves.h"
#include "render/landmarks.h"

namespace feri {

// TrackOptions::pose_tolerance for a rendered face (the synthetic loops, a round trip): its
// flow has no drift, and dlib over-reads its head turns.
constexpr double kRenderPoseTolerance = 0.1;

struct TrackOptions {
  int landmark_interval = 1;  // run the shape predictor every N frames, Lucas-Kanade in between
  // Frames tracked together (Tracker::step on a span): their shape predictions run in
  // parallel threads, the flow and the fusion in order; the results are the same as frame
  // by frame (1), only faster.
  int batch = 2;
  double verify_seconds = 1;  // verify the tracked face with a local detection this often (0: never)
  // One-euro filter on the landmarks, causal in Tracker::step (what on_frame sees);
  // track_video then smooths the whole video without lag instead (smooth_without_lag).
  bool smooth = true;
  // In inter-ocular distances per second (the landmarks are filtered in IOD units).
  OneEuroParams smoothing{2.0, 1.5, 1.0};
  // The cutoff of the whole video's smoothing: above the rate of speech's motion (syllables
  // at 3-6 a second move the jaw and lips at up to about 4 Hz), below the frame rate's half.
  // Run forwards and backwards, the filter's gain is the square of its own, so the cutoff
  // sits at twice the fastest motion it keeps, where that motion keeps nearly its size.
  double video_cutoff_hz = 8.0;
  double curve_correction = 0.5;  // drift correction: weight of the landmark curve over the flow point
  // Fusion of each landmark's flow with dlib's landmark. The flow is sub-pixel while the
  // texture holds, dlib is off by several pixels in ways that follow the expression and the
  // pose (on the rendered default face it hardly follows an outward lip-corner stretch, and
  // it misplaces the eye corners on a head turn), so the flow carries the motion and dlib
  // pulls it back only by drift_gain of the part of their disagreement beyond
  // dlib_tolerance (inter-ocular distances), per frame, the disagreement averaged over
  // drift_seconds (dlib's answer jumps from frame to frame where it is unsure). A landmark
  // whose flow fails the forward-backward check (error above fb_limit IOD; from a quarter
  // of it on, partly) moves as dlib's landmark does, keeping its offset from it.
  double dlib_tolerance = 0.1;
  // The tolerance on the outer lip points between the corners (49-53, 55-59): their flow
  // drifts as the lip deforms under its window, and dlib errs less there than at the
  // corners, which it hardly follows on a stretch.
  double lip_tolerance = 0.05;
  // The tolerance on the landmarks the head pose rests on (landmark_geometry::kPose): none.
  // On real video their flow drifts from dlib by a few pixels within seconds (the skin of
  // the nose bridge moves with the brows), within dlib_tolerance, and such a drift of the
  // bridge against the eye corners reads as a nod of many degrees, which the stabilisation
  // takes off every FAP and the renderer puts on the whole face. On a rendered face the
  // flow is exact and dlib over-reads a head turn, so tracking a render wants
  // kRenderPoseTolerance.
  double pose_tolerance = 0.0;
  double drift_gain = 0.5;
  double drift_seconds = 0.5;  // time constant of the disagreement average (0: each frame's own)
  double fb_limit = 0.02;
  // The inner lip middles (61-63, 65-67), whose flow breaks over the opening mouth: dlib
  // leads, the flow weighing flow_weight when they agree, falling to 0 at 0.1 IOD apart.
  double flow_weight = 0.5;
  // dlib's inner lip middles moved to the lips' edges in the picture (refine_inner_lips)
  // before they are fused.
  bool refine_lips = true;
  // The outer lips' middles (57, 51) placed by their edges against the skin where the
  // edges are clear (Tracker::Impl::place_lip_middles): the renderer moves each of those
  // vertices alone (FAPs 52, 51), a narrow dent in the lip's edge that dlib and the flow
  // window average away.
  bool lip_edges = true;
  // Keep each frame's flow and dlib landmarks in TrackedFrame (to tell which stage a
  // landmark's error comes from; off, they would double what a long video's track holds).
  bool keep_stages = false;
  // Lucas-Kanade window side in pixels for the expression landmarks (brows, lids, lips; at
  // most 15, the pyramid's border); the jaw line, eye corners, nose and curves use 15.
  int flow_window = 9;
  int64_t max_frames = -1;        // stop after this many frames (-1: all)
  bool threaded_decode = true;    // decode on a second thread
  // Called after every frame with the decoded image and its result (debug overlays).
  std::function<void(int64_t index, const cv::Mat& bgr, const struct TrackedFrame&)> on_frame;
  // Called after every frame: frames done, frames expected (-1 if unknown).
  std::function<void(int64_t done, int64_t total)> progress;
};

struct TrackedFrame {
  bool found = false;     // a face was tracked in this frame
  bool detected = false;  // the full-frame detector ran on this frame
  std::vector<cv::Point2f> landmarks;  // 68, image pixels, smoothed
  std::vector<cv::Point2f> unsmoothed; // 68: the fused landmarks before smoothing
  // What the fusion started from (TrackOptions::keep_stages; else empty): the flow's
  // landmarks and dlib's (empty on a detection's frame, dlib's also where it did not run).
  std::vector<cv::Point2f> flow, dlib;
  render::CurvePoints curves;          // dense edge curves, image pixels
  HeadPose pose;
};

// The side in pixels of the image window whose motion landmark i follows: its Lucas-Kanade
// window (TrackOptions::flow_window for the expression landmarks, 15 for the jaw line, the
// eye corners and the nose); 0 for the inner lip middles, where dlib leads.
int flow_window_of(size_t landmark, const TrackOptions& options);

// Frame-by-frame tracker (the state between frames). The detector must outlive it.
class Tracker {
 public:
  Tracker(const render::LandmarkDetector& detector, fap::Rational rate, TrackOptions options = {});
  ~Tracker();
  Tracker(Tracker&&) noexcept;
  TrackedFrame step(const cv::Mat& bgr);
  // Consecutive frames at once (see TrackOptions::batch); one result per frame, in order.
  std::vector<TrackedFrame> step(std::span<const cv::Mat> frames);
  int64_t detections() const;  // full-frame detector runs
  int64_t predictions() const; // shape predictor runs

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace feri
