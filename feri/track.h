// Tracking a video of a real face and encoding it as FAPs (issue 5).
//
// Per frame: pyramidal Lucas-Kanade flow of the landmarks and of dense points along the
// seven edge curves of the FERI method, fused with dlib's 68 landmarks
// (render::LandmarkDetector), which correct the flow's drift (TrackOptions), their inner lip
// points moved to the lips' colour edges (refine_inner_lips); the upper outer lip and the
// eyelids also flow from the key frame (the frame of the last detection), which carries no
// drift; the flow points are pulled back to the curves derived from the landmarks; a
// one-euro filter smooths the landmarks without lagging on fast motion. The face is
// detected (dlib HOG) on the first frame and again whenever tracking is lost; once a second
// a detection on a window around the tracked face verifies it.
//
// Encoding: each frame is stabilised to the neutral frame's pose (roll, scale, position and
// the head turn undone, the turn through the mesh template's depths: NeutralPose, the
// renderer's own model), its inner lip points move towards their lips' bodies
// (move_towards_lip_bodies), its landmarks become MPEG-4 feature points
// (spec/landmark-feature-points.tsv) and fap::encode_displacements turns them into FAPs,
// after the displacement that the jaw and eyelid FAPs carry onto other points
// (spec/fap-influence.tsv) is taken off those points, so that rendering the FAPs moves each
// point once. FAPs 48-50 come from the head pose relative to the neutral frame in the
// renderer's weak-perspective model (NeutralPose: the rigid landmarks against the neutral
// frame's, with the mesh template's depths). The absolute pose of each frame (roll from the
// eye line, yaw and pitch from cv::solvePnP on a generic 3D face) serves the choice of the
// neutral frame. FAPs the landmarks cannot observe are masked out; frames where the face
// was lost are masked out entirely.
#pragma once

#include <array>
#include <bitset>
#include <cstdint>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/one_euro.h"
#include "render/curves.h"
#include "render/landmarks.h"
#include "render/similarity.h"

namespace feri {

// ---------------------------------------------------------------------------------------
// The landmark to feature point map (spec/landmark-feature-points.tsv, compiled in)

struct LandmarkFeaturePoint {
  std::string id;              // "2.1"
  std::vector<int> landmarks;  // iBUG indices; the point is their mean
  std::string description;
};
const std::vector<LandmarkFeaturePoint>& landmark_feature_points();

// The feature points of 68 landmarks (image pixels) in the MPEG-4 face frame.
fap::FeaturePoints feature_points_from_landmarks(std::span<const cv::Point2f> landmarks);

// ---------------------------------------------------------------------------------------
// Edge curves: the seven closed curves of the FERI method, densely and evenly sampled.

// Closed Catmull-Rom splines through control points derived from the landmarks, resampled
// by arc length to render::kCurves' sample counts, starting at a fixed landmark so that
// sample i corresponds frame to frame.
render::CurvePoints edge_curves(std::span<const cv::Point2f> landmarks);

// ---------------------------------------------------------------------------------------
// Geometry

// The least-squares similarity (render/similarity.h): the stabilisation fits it on the
// rigid landmarks.
using render::Similarity;
using render::fit_similarity;
// The rigid landmarks the stabilisation uses: eye corners and the nose.
std::span<const int> rigid_landmarks();

double inter_ocular(std::span<const cv::Point2f> landmarks);  // distance between the eye centres

// Head pose in radians, each positive in its FAP's direction: pitch down (48), yaw to the
// face's left (49), roll to the face's right (50). Absolute (camera frame): the choice of
// the neutral frame uses it; FAPs 48-50 come from NeutralPose.
struct HeadPose {
  double pitch = 0, yaw = 0, roll = 0;
};
// Roll from the eye line; yaw and pitch from cv::solvePnP of the rigid landmarks against a
// generic 3D face (a pinhole camera with focal length = the image width).
HeadPose estimate_pose(std::span<const cv::Point2f> landmarks, cv::Size image);

// ---------------------------------------------------------------------------------------
// The inner lip edges (feri/inner_lips.cpp)

struct InnerLipEdges {
  bool open = false;           // the colour leaves both lips' somewhere on this column
  float upper = 0, lower = 0;  // y of the upper and lower inner lip edges (when open)
  // Where an edge lies inside the guess (further into the mouth): the largest colour
  // distance between the two, in spreads (0 where the edge lies outside it).
  float upper_doubt = 0, lower_doubt = 0;
};
// A lip's colour in a YCrCb image (CV_32FC3) with 68 landmarks in its pixels: the median
// and the spread (1.4826 x the median absolute deviation, at least 4 levels) per channel of
// samples on the upper (or lower) lip near its outer contour.
struct LipColour {
  cv::Vec3f mean, sigma;
  float distance(const cv::Vec3f& ycc) const;  // RMS over the channels, in spreads
};
// Throws std::invalid_argument unless there are 68 landmarks.
LipColour lip_colour(const cv::Mat& ycc, std::span<const cv::Point2f> landmarks, bool lower);
// One column at x: from the outer upper lip point's height down to the outer lower one's,
// with the current guesses of the inner points between. An inner edge is where the colour
// is more than 3 spreads from both lips' (teeth, the cavity), to a quarter of a pixel.
InnerLipEdges inner_lip_edges(const cv::Mat& ycc, const LipColour& upper, const LipColour& lower, float x, float outer_up,
                              float inner_up, float inner_low, float outer_low);
// The inner lip middles and midpoints (61-63, 65-67) of 68 landmarks moved to the lips'
// edges in `bgr` (their heights only) where the mouth is open: out to an edge further out
// than the point, in to one further in only where the colour between is clearly lip
// (within 1.5 spreads); not at all where the edges are less than 0.05 inter-ocular
// distances apart (the line where closed lips meet), fully from 0.1 on.
void refine_inner_lips(const cv::Mat& bgr, std::vector<cv::Point2f>& landmarks);
// The inner lip middles and midpoints of stabilised landmarks (encode_track) moved towards
// their lips' bodies: where each inner point would be had it moved from the neutral frame as
// its outer counterpart did (the FAP of the same name with "_o": lower_t_midlip and
// lower_t_midlip_o). The picture's point weighs 0.35 against the body's: the inner edges
// read 1-3 px off the rendered vertices (the lower lip's inner part, the photo's line of
// contact stretched open, reads as not lip), and lips mostly move as bodies (xface's
// streams move each inner point with its outer one, r 0.74-1.00). Where the lips meet, the
// picture shows only the line of contact: each inner point stays on its side of it or
// passes it towards its body (pressed lips pass each other in MPEG-4's terms,
// lower_t_midlip and raise_b_midlip both positive). Where they part (from 0.05 inter-ocular
// distances, fully from 0.1, as refine_inner_lips), an inner edge seen 0.05 or more from its
// body's place (fully from 0.075) is taken alone: the outer point's flow has lost the lip,
// as it does on the lower lip of xface's streams.
void move_towards_lip_bodies(std::vector<cv::Point2f>& stabilised, std::span<const cv::Point2f> neutral);

// ---------------------------------------------------------------------------------------
// Tracking

struct TrackOptions {
  int landmark_interval = 1;  // run the shape predictor every N frames, Lucas-Kanade in between
  // Frames tracked together (Tracker::step on a span): their shape predictions run in
  // parallel threads, the flow and the fusion in order; the results are the same as frame
  // by frame (1). BM_Track on franck: 232 frames/s with 2, 191 with 1, on 2 cores.
  int batch = 2;
  double verify_seconds = 1;  // verify the tracked face with a local detection this often (0: never)
  // One-euro filter on the landmarks: causal in Tracker::step; track_video then also runs
  // it backwards over the whole video and averages the two, so the result does not lag.
  bool smooth = true;
  // In inter-ocular distances per second (the landmarks are filtered in IOD units).
  OneEuroParams smoothing{2.0, 1.5, 1.0};
  double curve_correction = 0.5;  // drift correction: weight of the landmark curve over the flow point
  // Fusion of each landmark's flow with dlib's landmark. The flow is sub-pixel while the
  // texture holds, dlib is off by several pixels in ways that follow the expression and the
  // pose (on the rendered default face it hardly follows an outward lip-corner stretch, 0-2
  // px of 9, and misplaces the eye corners by up to 5 px on a head turn), so
  // the flow carries the motion and dlib pulls it back only by drift_gain of the part of
  // their disagreement beyond dlib_tolerance (inter-ocular distances), per frame, the
  // disagreement averaged over drift_seconds (dlib's answer jumps from frame to frame where
  // it is unsure). A landmark whose flow fails the forward-backward check (error above
  // fb_limit IOD; from a quarter of it on, partly) moves as dlib's landmark does, keeping
  // its offset from it.
  double dlib_tolerance = 0.1;
  // The tolerance on the outer lip points between the corners (49-53, 55-59): their flow
  // drifts as the lip deforms under its window (the lower lip's middle by 3-4 px on the
  // second closed loop, raise_b_midlip_o r 0.84; 0.92 with this), and dlib errs less there
  // than at the corners, which it hardly follows on a stretch.
  double lip_tolerance = 0.05;
  double drift_gain = 0.5;
  double drift_seconds = 0.5;  // time constant of the disagreement average (0: each frame's own)
  double fb_limit = 0.02;
  // The inner lip middles (61-63, 65-67), whose flow breaks over the opening mouth: dlib
  // leads, the flow weighing flow_weight when they agree, falling to 0 at 0.1 IOD apart.
  double flow_weight = 0.5;
  // dlib's inner lip middles moved to the lips' edges in the picture (refine_inner_lips)
  // before they are fused.
  bool refine_lips = true;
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
  render::CurvePoints curves;          // dense edge curves, image pixels
  HeadPose pose;
};

// A video that cannot be tracked: no frames, no face, unreadable. The message names the file.
struct TrackError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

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

struct Track {
  std::string source;
  fap::Rational rate{25, 1};
  cv::Size size;
  std::vector<TrackedFrame> frames;
  int64_t lost = 0;         // frames without a face
  int64_t detections = 0;   // full-frame detector runs
  int64_t predictions = 0;  // shape predictor runs
  double seconds = 0;       // wall time of decoding and tracking
};

// Decodes and tracks a whole video. Throws TrackError for an unreadable file, a file without
// a video stream (audio only), zero frames, or no face in any frame.
Track track_video(const std::string& path, const render::LandmarkDetector& detector, const TrackOptions& options = {});

// ---------------------------------------------------------------------------------------
// Encoding

// The rule for --neutral-frame auto: among the frames with a face (of the first
// `window_seconds` if it is positive; by default the whole video, because a performer does
// not always start neutral: franck.mp4 smiles through its first 5 s, whose median mouth is
// 1.01 inter-ocular distances wide against 0.76 over frames 0-949) whose mouth opening is
// in the lowest quarter of theirs, the one minimising
//   mouth opening + |mouth width - median| + |brow height - median| + |eye opening - median|
//   + |yaw - median| + |pitch - median| + |roll - median|
// with lengths in inter-ocular distances of the frame itself (stabilised, so scale-free) and
// angles in radians. Throws TrackError when no frame has a face.
int64_t choose_neutral_frame(const Track& track, double window_seconds = 0);

// The FAPs the tracker observes: every displacement FAP whose feature point is in the
// landmark map and moves in the image plane (x or y), and FAPs 48-50.
std::bitset<fap::kNumFaps> observable_faps();

struct Encoded {
  int64_t neutral = 0;
  fap::Fapu fapu;
  std::vector<fap::Frame> frames;  // one per tracked frame; lost frames have an empty mask
};
// neutral < 0: choose_neutral_frame. Throws TrackError when the neutral frame has no face
// or is out of range.
Encoded encode_track(const Track& track, int64_t neutral = -1, bool round = true);

// The stabilised landmarks of frame f: its landmarks mapped into the neutral frame's pose by
// the similarity of the rigid landmarks (image-plane motion only; encode_track undoes the
// head turn as well, through NeutralPose).
std::vector<cv::Point2f> stabilise(std::span<const cv::Point2f> frame, std::span<const cv::Point2f> neutral);

// Head pose of a frame relative to the neutral frame, in the renderer's own model
// (render::Deformer): every landmark has the mesh template's depth (template units towards
// the viewer, times the scale of the similarity from the template's landmark vertices to
// the neutral landmarks, as render/fit.cpp scales them), and a frame is the neutral landmarks
// turned by yaw and pitch through those depths (weak perspective: x cos yaw + depth sin yaw,
// y cos pitch + depth sin pitch), rolled in the image plane, scaled and moved:
//   p = scale R(roll) (x cos(yaw) + d sin(yaw), y cos(pitch) + d sin(pitch)) + t
// with x, y relative to the neutral rigid landmarks' centroid, R(roll) counter-clockwise on
// screen for positive roll. Fitted on the rigid landmarks (eye corners and nose bridge; the
// outer corners' height, which the lids and brows pull, counts for less) by Gauss-Newton
// with Huber weights (a stray landmark does not tilt the pose). Angles are positive in
// their FAPs' directions, so FAPs 48-50 are the angles themselves.
struct RelativePose {
  double pitch = 0, yaw = 0, roll = 0, scale = 1;
  cv::Point2d t;  // image position of the neutral centroid
};
class NeutralPose {
 public:
  // Throws std::runtime_error when the mesh template (the depths) cannot be loaded.
  explicit NeutralPose(std::span<const cv::Point2f> neutral);
  // with_pitch = false: pitch held at 0 (the other five parameters fitted).
  RelativePose fit(std::span<const cv::Point2f> frame, bool with_pitch = true) const;
  // Landmark i of the neutral frame moved by the pose (the model above).
  cv::Point2f apply(const RelativePose& pose, size_t i, cv::Point2f neutral_point) const;
  // The frame's landmarks with the pose undone (each by its own depth): the neutral frame's
  // pose, so that the remaining displacements are the expression's. (encode_track uses it
  // with the pitch held at 0: see there.)
  std::vector<cv::Point2f> stabilise(std::span<const cv::Point2f> frame, const RelativePose& pose) const;
  float depth(size_t landmark) const { return depth_[landmark]; }  // pixels

 private:
  std::vector<cv::Point2f> neutral_;
  std::vector<float> depth_;
  cv::Point2d centre_;
};

// ---------------------------------------------------------------------------------------
// Output helpers

// The --curves JSON document (spec: feri-curves, described in feri/track.cpp's writer).
std::string curves_json(const Track& track);
// Draws landmarks (dots) and curves (polylines) onto a frame.
void draw_overlay(cv::Mat& bgr, const TrackedFrame& f);

}  // namespace feri
