#include "feri/track/tracker.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <future>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "feri/track/edge_curves.h"
#include "feri/track/inner_lips.h"
#include "feri/track/landmark_geometry.h"
#include "feri/track/lid_windows.h"

namespace feri {

namespace {

using namespace landmark_geometry;
using render::kCurves;
using render::kNumCurves;

const cv::Size kWin(15, 15);
constexpr int kLevels = 3;
const cv::TermCriteria kTerm(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.03);  // Lucas-Kanade iterations
// The landmarks whose flow uses TrackOptions::flow_window (brows, lids, lips); the jaw
// line, the eye corners and the nose use kWin.
bool in_small_window(size_t i) { return i >= 17 && !is_rigid(i); }
// How far (inter-ocular distances) an upper lid's flow from the key frame may land from the
// frame-to-frame flow's point and still replace it: the skin in its window stretches and
// folds as the brows move, and across a large brow motion the flow from the key frame can
// lock on the wrong fold (and pass the forward-backward check there).
constexpr double kUpperLidKeyGate = 0.03;

}  // namespace

int flow_window_of(size_t i, const TrackOptions& o) {
  if ((i >= 61 && i <= 63) || (i >= 65 && i <= 67)) return 0;
  return in_small_window(i) ? o.flow_window : kWin.width;
}

struct Tracker::Impl {
  const render::LandmarkDetector& det;
  TrackOptions opt;
  double dt;
  int verify_frames;

  bool tracking = false;
  std::vector<cv::Mat> prev_pyr;
  std::vector<cv::Point2f> lm;     // fused landmarks (unsmoothed): the flow's starting points
  std::vector<cv::Point2f> dense;  // curve points, all curves concatenated
  std::vector<cv::Point2f> dlib_offset;  // fused - dlib at the last frame dlib ran (empty: none yet)
  std::vector<cv::Point2f> disagreement;  // dlib - track, averaged (TrackOptions::drift_seconds)
  float drift_alpha = 1;
  // The shape predictor's box: set by a detection, then moved with the image motion of the
  // rigid landmarks (never derived from the predictor's own output, which would feed back
  // into its next input and drift); re-anchored by each verification's detection.
  cv::Point2f box_c;
  float box_s = 0;
  double iod_ref = 1;              // filter units
  std::vector<OneEuroFilter> filters;
  // The key frame: the pyramid and the landmarks of the frame the face was last detected
  // on (flow_from_key_frame).
  std::vector<cv::Mat> key_pyr;
  std::vector<cv::Point2f> key_lm;
  // Per landmark, the height of its flow window's texture above it in the key frame
  // (lid_window_heights; zero but for the upper lids).
  std::vector<float> key_height;
  // The outer lips' middles in the key frame (key_lip_middles, kLipMiddles): each lip's
  // thickness there, how far the middle's edge lies below its neighbours' (NaN: the edges
  // are not clear), and how far the middle lies below its own edge.
  struct KeyLip {
    float thickness = 0, dent = std::numeric_limits<float>::quiet_NaN(), below_edge = 0;
  };
  std::array<KeyLip, 2> key_lip;
  int64_t frame = 0, since_verify = 0, since_predict = 0;
  int64_t detections = 0, predictions = 0;

  Impl(const render::LandmarkDetector& d, fap::Rational rate, TrackOptions o) : det(d), opt(std::move(o)) {
    dt = rate.num > 0 && rate.den > 0 ? double(rate.den) / double(rate.num) : 1.0 / 25;
    verify_frames = opt.verify_seconds > 0 ? std::max(1, int(std::lround(opt.verify_seconds / dt))) : 0;
    filters.assign(2 * render::kNumLandmarks, OneEuroFilter(opt.smoothing));
    drift_alpha = opt.drift_seconds > 0 ? float(1 - std::exp(-dt * std::max(1, opt.landmark_interval) / opt.drift_seconds)) : 1.f;
  }

  // dlib leads (TrackOptions::flow_weight) on the inner lip middles (61-63, 65-67), whose
  // flow breaks as the mouth opens and closes over the cavity. (On the jaw line it would
  // follow dlib's chin, which turns with the head where the renderer's stays: shift_jaw would
  // read the turn, and the carry correction would put it on the lip corners.)
  static bool dlib_leads(size_t i) { return (i >= 61 && i <= 63) || (i >= 65 && i <= 67); }
  static bool outer_lip_between_corners(size_t i) { return (i >= 49 && i <= 53) || (i >= 55 && i <= 59); }
  // The points that also flow from the key frame (flow_from_key_frame): the outer lips
  // less their corners and the points beside them, and the eyelids (the eye contours less
  // their corners).
  static bool lower_lip_middle(size_t i) { return i >= 56 && i <= 58; }  // the middle and its midpoints
  static bool flows_from_key_frame(size_t i) {
    return (i >= 49 && i <= 53) || lower_lip_middle(i) || (i >= 37 && i <= 47 && i != 39 && i != 42 && i != 45);
  }

  // dlib's landmarks in `box` (stable: LandmarkDetector::stable_landmarks), the
  // inner lips refined on the picture.
  std::vector<cv::Point2f> predict(const cv::Mat& bgr, const cv::Rect& box, bool stable = false) const {
    std::vector<cv::Point2f> d = stable ? det.stable_landmarks(bgr, box) : det.landmarks(bgr, box);
    if (opt.refine_lips) refine_inner_lips(bgr, d);
    return d;
  }

  static cv::Rect square(cv::Point2f c, float side) {
    return {int(std::lround(c.x - side / 2)), int(std::lround(c.y - side / 2)), int(std::lround(side)), int(std::lround(side))};
  }
  void anchor(const cv::Rect& box) {
    box_c = {float(box.x + box.width / 2.0), float(box.y + box.height / 2.0)};
    box_s = float(std::sqrt(double(box.area())));
  }

  void init(const cv::Rect& box, const std::vector<cv::Point2f>& l) {
    anchor(box);
    iod_ref = std::max(1e-3, inter_ocular(l));
    lm = l;
    const render::CurvePoints c = edge_curves(l);
    dense.clear();
    for (const auto& v : c) dense.insert(dense.end(), v.begin(), v.end());
    for (auto& f : filters) f.reset();
    dlib_offset.clear();
    disagreement.clear();
    tracking = true;
    since_verify = since_predict = 0;
  }

  bool detect_and_init(const cv::Mat& bgr) {
    ++detections;
    std::vector<render::DetectedFace> faces = det.detect(bgr);
    if (faces.empty()) {
      tracking = false;
      return false;
    }
    ++predictions;
    // The flow starts from these points and keeps their errors, and the neutral frame's
    // FAPU comes from them: the predictor recentred and averaged over jittered boxes
    // (once per detection): one plain prediction on the detector's box places the lip
    // corners too wide, which would make MW large and every corner FAP low.
    init(faces[0].box, predict(bgr, faces[0].box, true));
    return true;
  }

  // A detection in a window around the tracked face: is the face still there? Returns the
  // detector's box for it, or an empty rectangle.
  cv::Rect verify(const cv::Mat& bgr, const cv::Rect& box) {
    const int grow = box.width * 2 / 5;
    cv::Rect roi(box.x - grow, box.y - grow, box.width + 2 * grow, box.height + 2 * grow);
    roi &= cv::Rect(0, 0, bgr.cols, bgr.rows);
    if (roi.width < 40 || roi.height < 40) return {};
    for (const render::DetectedFace& f : det.detect(bgr(roi))) {
      const cv::Rect b(f.box.x + roi.x, f.box.y + roi.y, f.box.width, f.box.height);
      const double inter = (b & box).area();
      if (inter > 0.3 * std::min(b.area(), box.area())) return b;
    }
    return {};
  }

  // Phase 1 of a frame: the flow of the landmarks and curve points from the previous frame.
  struct Flow {
    std::vector<cv::Mat> pyr;
    std::vector<cv::Point2f> flow;  // landmarks (failed points moved with the rigid similarity)
    std::vector<cv::Point2f> dense;  // curve points
    std::vector<uchar> dense_ok;
    std::vector<float> fb;  // landmarks: forward-backward error of the flow in pixels (1e9: failed)
    cv::Rect box;
    cv::Point2f box_c;
    float box_s = 0;
    bool lost = false;
  };

  static std::vector<cv::Mat> pyramid(const cv::Mat& bgr) {
    cv::Mat grey;
    cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
    std::vector<cv::Mat> pyr;
    cv::buildOpticalFlowPyramid(grey, pyr, kWin, kLevels);
    return pyr;
  }

  // `pyr`: the frame's pyramid, when the caller has built it already.
  Flow flow_to(const std::vector<cv::Mat>& from_pyr, const std::vector<cv::Point2f>& from_lm,
               const std::vector<cv::Point2f>& from_dense, cv::Point2f from_box_c, float from_box_s,
               const cv::Mat& bgr, std::vector<cv::Mat> pyr = {}) const {
    Flow r;
    r.pyr = pyr.empty() ? pyramid(bgr) : std::move(pyr);
    if (!tracking) return r;
    const cv::Rect image(0, 0, bgr.cols, bgr.rows);
    const size_t nl = from_lm.size();
    // Two groups, each with its own window: the expression landmarks (brows, lids, lips)
    // with flow_window; the jaw line, the rigid landmarks and the curve points with kWin.
    // The small window follows a feature's own motion where the skin around it moves less
    // (a stretched lip corner, a raised brow); the jaw line's weak contour needs the larger
    // one, and so do the rigid landmarks on fast head motion, and the nose tip and nostrils:
    // with the small window the tracked FAPs reproduce a real performer's frames worse.
    const cv::Size small(opt.flow_window, opt.flow_window);
    auto in_small = [&](size_t i) { return i < nl && in_small_window(i); };
    // Points (landmarks first) from pyramid `a` to `b`, each with its group's window; the
    // results in the points' order.
    const std::vector<cv::Point2f> shift = lid_window_shifts(from_lm, opt.flow_window);
    auto flow = [&](const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b, const std::vector<cv::Point2f>& pts,
                    std::vector<cv::Point2f>& next, std::vector<uchar>& status) {
      std::vector<cv::Point2f> pts_s, pts_l, next_s, next_l;
      for (size_t i = 0; i < pts.size(); ++i) (in_small(i) ? pts_s : pts_l).push_back(i < nl ? pts[i] + shift[i] : pts[i]);
      std::vector<uchar> st_s, st_l;
      std::vector<float> err;
      cv::calcOpticalFlowPyrLK(a, b, pts_s, next_s, st_s, err, small, kLevels, kTerm);
      cv::calcOpticalFlowPyrLK(a, b, pts_l, next_l, st_l, err, kWin, kLevels, kTerm);
      next.resize(pts.size());
      status.resize(pts.size());
      for (size_t i = 0, j_s = 0, j_l = 0; i < pts.size(); ++i)
        if (in_small(i)) next[i] = next_s[j_s], status[i] = st_s[j_s], ++j_s;
        else next[i] = next_l[j_l], status[i] = st_l[j_l], ++j_l;
      for (size_t i = 0; i < nl; ++i) next[i] -= shift[i];
    };
    std::vector<cv::Point2f> pts = from_lm, next;
    pts.insert(pts.end(), from_dense.begin(), from_dense.end());
    std::vector<uchar> status;
    flow(from_pyr, r.pyr, pts, next, status);
    std::vector<int> good;
    int good_lm = 0;
    for (size_t i = 0; i < next.size(); ++i) status[i] = status[i] && image.contains(cv::Point(next[i]));
    for (size_t i = 0; i < nl; ++i) {
      good_lm += status[i];
      if (status[i] && is_rigid(i)) good.push_back(int(i));
    }
    r.lost = good_lm < int(nl) / 2 || good.size() < 4;
    r.flow.assign(next.begin(), next.begin() + long(nl));
    {
      // Forward-backward check of the landmarks' flow: tracked back to the previous frame, a
      // point that does not land where it started has lost its texture (an opening mouth, a
      // blink, an occlusion) and is handed to dlib in finish().
      std::vector<cv::Point2f> back;
      std::vector<uchar> bst;
      flow(r.pyr, from_pyr, r.flow, back, bst);
      r.fb.assign(nl, 1e9f);
      for (size_t i = 0; i < nl; ++i)
        if (status[i] && bst[i]) r.fb[i] = float(norm(back[i] - from_lm[i]));
    }
    // The upper lids' windows less what the brows lifted them by (lid_windows.h), after the
    // check, which compares the windows' own flow.
    const std::vector<cv::Point2f> lift = brow_lifts(from_lm, r.flow, status, key_height, opt.flow_window);
    for (size_t i = 0; i < nl; ++i) r.flow[i] -= lift[i];
    flow_from_key_frame(r, status);
    r.dense.assign(next.begin() + long(nl), next.end());
    r.dense_ok.assign(status.begin() + long(nl), status.end());
    if (!r.lost) {
      const Similarity s = fit_similarity(from_lm, r.flow, good);
      for (size_t i = 0; i < nl; ++i)
        if (!status[i]) r.flow[i] = s(from_lm[i]);
      r.box_c = s(from_box_c);
      r.box_s = float(from_box_s * s.scale());
      // The scale check on the similarity of all the rigid landmarks that tracked, not on
      // the eye centres' distance (means of the eye contours, with the lids), which a blink
      // can halve in one frame while the nose holds.
      const double ratio = s.scale();
      r.lost = ratio < 0.7 || ratio > 1.4;
    }
    if (!r.lost) {
      r.box = square(r.box_c, r.box_s);
      if ((r.box & image).area() < r.box.area() / 2) r.lost = true;
    }
    return r;
  }

  // A verification's detection re-anchors the predictor's box only when the tracked box has
  // drifted from it: dlib's landmarks depend on the box (on a face with a weak outline, a
  // few pixels of box move the jaw line and the eye corners by several pixels), so
  // re-anchoring on the detector's own jitter once a second would step every landmark.
  static void reanchor(Flow& f, const cv::Rect& b) {
    const cv::Point2f c(float(b.x + b.width / 2.0), float(b.y + b.height / 2.0));
    const float side = float(std::sqrt(double(b.area())));
    if (norm(c - f.box_c) > 0.15 * side || std::abs(std::log(side / std::max(1e-3f, f.box_s))) > 0.15) {
      f.box_c = c;
      f.box_s = side;
    }
  }

  // The outer lips and the eyelids also flow from the key frame, starting where the flow
  // from the previous frame put them: where that flow passes the forward-backward check and
  // lands within 0.1 IOD (the upper lids: kUpperLidKeyGate), it takes the place of the
  // frame-to-frame flow, which adds a little error at every frame (on real streams it
  // carries the upper lip away within seconds) and loses the lids' texture on a blink; the
  // price is slightly smaller blinks. On the lower lip its own check error also takes the
  // place of the frame-to-frame one: that flow fails the check on fast motion, and the point
  // handed to dlib then moves by dlib's smaller steps, which ratchets the lip upwards cycle
  // after cycle (the lids and the upper lip keep the frame-to-frame check, which hands a
  // blink's lids to dlib; without it the upper lip read real motion worse). Not the lip
  // corners and the lower lip's points beside them, which on a real face fold as they
  // stretch, nor the jaw line. One pyramid level: the starting point is close.
  void flow_from_key_frame(Flow& r, const std::vector<uchar>& status) const {
    if (key_pyr.empty() || key_lm.size() != r.flow.size()) return;
    const double iod = std::max(1e-3, inter_ocular(r.flow));
    std::vector<size_t> idx;
    std::vector<cv::Point2f> from, to;
    const std::vector<cv::Point2f> shift = lid_window_shifts(key_lm, opt.flow_window);
    const std::vector<cv::Point2f> lift = brow_lifts(key_lm, r.flow, status, key_height, opt.flow_window);
    for (size_t i = 0; i < r.flow.size(); ++i)
      if (flows_from_key_frame(i) && status[i])
        idx.push_back(i), from.push_back(key_lm[i] + shift[i]), to.push_back(r.flow[i] + shift[i] + lift[i]);
    if (idx.empty()) return;
    const cv::Size win(opt.flow_window, opt.flow_window);
    std::vector<uchar> st, back_st;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(key_pyr, r.pyr, from, to, st, err, win, 1, kTerm, cv::OPTFLOW_USE_INITIAL_FLOW);
    std::vector<cv::Point2f> back = from;
    cv::calcOpticalFlowPyrLK(r.pyr, key_pyr, to, back, back_st, err, win, 1, kTerm, cv::OPTFLOW_USE_INITIAL_FLOW);
    for (size_t k = 0; k < idx.size(); ++k) {
      cv::Point2f& p = r.flow[idx[k]];
      const cv::Point2f q = to[k] - shift[idx[k]] - lift[idx[k]];
      const double fb = norm(back[k] - from[k]);
      const double gate = is_upper_lid(idx[k]) ? kUpperLidKeyGate : 0.1;
      if (st[k] && back_st[k] && fb < opt.fb_limit * iod && norm(q - p) < gate * iod) {
        p = q;
        if (lower_lip_middle(idx[k])) r.fb[idx[k]] = float(fb);
      }
    }
  }

  // An outer lip's middle between the points beside it (the lower lip's midpoints, the
  // upper lip's peaks), the inner point that gives the lip's thickness there, and how far
  // (lip colour spreads) the skin must lie from the lip for a frame's edges to be read.
  // Whether a face shows clear lip edges is decided at the key frame, at kKeyClear (real
  // lips lie nearer their skin). The lower lip declines below that on any frame: the flow
  // loses a lower lip pulled down fast, and the scan then misses it. The upper lip's flow
  // holds, but the contrast of its thin, soft edge wavers about kKeyClear from frame to
  // frame (a smile), and declining on some frames stepped the point between the edge's
  // place and the flow's.
  struct LipMiddle {
    size_t middle, side_a, side_b, inner;
    bool upper;
    float clear;
  };
  static constexpr float kKeyClear = 3;
  static constexpr LipMiddle kLipMiddles[2] = {{57, 56, 58, 66, false, 3}, {51, 50, 52, 62, true, 1.5f}};
  // The lip's edges against the skin (outer_lip_edges) on the columns of its middle and the
  // points beside it, each from 0.6 of the lip's thickness into the lip to 0.8 out of it;
  // the middle's over the span of its two guesses.
  static std::array<float, 3> lip_edges(const cv::Mat& bgr, const std::vector<cv::Point2f>& l, const LipMiddle& m, float high,
                                        float low, float thickness, float clear) {
    const float skin = m.upper ? -1.f : 1.f;  // the skin's side of the lip, in image y
    const float in = -skin * 0.6f * thickness, out = skin * 0.8f * thickness;
    const float lip_end = m.upper ? low : high, skin_end = m.upper ? high : low;
    return outer_lip_edges(bgr, l, m.upper, {l[m.side_a].y + in, lip_end + in, l[m.side_b].y + in},
                           {l[m.side_a].y + out, skin_end + out, l[m.side_b].y + out}, clear);
  }
  // How far the middle's edge lies below the line of the others'.
  static float dent(const std::array<float, 3>& e) { return e[1] - 0.5f * (e[0] + e[2]); }
  void key_lip_middles(const cv::Mat& bgr) {
    for (size_t k = 0; k < 2; ++k) {
      const LipMiddle& m = kLipMiddles[k];
      const float y = lm[m.middle].y;
      key_lip[k].thickness = std::fabs(y - lm[m.inner].y);
      const std::array<float, 3> e = lip_edges(bgr, lm, m, y, y, key_lip[k].thickness, kKeyClear);
      key_lip[k].dent = dent(e);
      key_lip[k].below_edge = y - e[1];
    }
  }
  // The outer lips' middles (57, 51) placed by the picture (TrackOptions::lip_edges), where
  // the edges of the middle and of the points beside it are clear; else the flow's point
  // stays. The lower lip's midpoints carry the lip by their flow, and its middle sits as far
  // from their line as its edge does from theirs, against the key frame: a head turn or nod,
  // which shifts the edges from their landmarks alike, mostly cancels. The upper lip's
  // middle sits at its own edge, as far from it as in the key frame: its peaks (50, 52),
  // which no FAP moves, step by a pixel where dlib's answer for them shifts (a smile), and a
  // line through them carried that into the middle.
  void place_lip_middles(std::vector<cv::Point2f>& l, const cv::Mat& bgr) const {
    const float scale = float(inter_ocular(l) / std::max(1e-3, inter_ocular(key_lm)));
    for (size_t k = 0; k < 2; ++k) {
      const LipMiddle& m = kLipMiddles[k];
      if (!std::isfinite(key_lip[k].dent)) continue;
      const float line = 0.5f * (l[m.side_a].y + l[m.side_b].y);
      const float body = line + (key_lm[m.middle].y - 0.5f * (key_lm[m.side_a].y + key_lm[m.side_b].y)) * scale;
      const float y = l[m.middle].y;
      const std::array<float, 3> e = lip_edges(bgr, l, m, std::min(y, body), std::max(y, body), key_lip[k].thickness * scale, m.clear);
      const float d = dent(e);
      if (!std::isfinite(d)) continue;
      l[m.middle].y = m.upper ? e[1] + key_lip[k].below_edge * scale : body + d - key_lip[k].dent * scale;
    }
  }

  // Phase 3: fuse the flow with dlib's landmarks `d` (empty: flow only), correct the curve
  // points' drift, commit the state and produce the frame's result.
  TrackedFrame finish(Flow& f, const std::vector<cv::Point2f>& d, const cv::Mat& bgr, bool lost) {
    TrackedFrame out;
    if (tracking && !lost) {
      if (opt.keep_stages) out.flow = f.flow, out.dlib = d;
      std::vector<cv::Point2f> fused = f.flow;
      if (!d.empty()) {
        const double iod = std::max(1e-3, inter_ocular(d));
        if (disagreement.empty()) disagreement.assign(d.size(), cv::Point2f(0, 0));
        for (size_t i = 0; i < fused.size(); ++i) {
          const double e = norm(f.flow[i] - d[i]) / iod;
          if (dlib_leads(i)) {
            const float w = float(opt.flow_weight * std::max(0.0, 1.0 - e / 0.1));
            fused[i] = f.flow[i] * w + d[i] * (1 - w);
            continue;
          }
          // The flow carries the motion; dlib pulls back only the part of the disagreement
          // beyond its tolerance. A point whose flow failed the check moves as dlib's
          // landmark does: dlib's place plus its offset from the track at the last frame
          // (taking dlib's place itself would step the point by dlib's bias, several pixels
          // at a stretched lip corner, and the step would stay).
          const double fb0 = opt.fb_limit / 4, fail = std::clamp((f.fb[i] / iod - fb0) / (opt.fb_limit - fb0), 0.0, 1.0);
          const cv::Point2f carried = dlib_offset.empty() ? d[i] : d[i] + dlib_offset[i];
          const cv::Point2f p = f.flow[i] + (carried - f.flow[i]) * float(fail);
          // The drift correction acts on the disagreement averaged over drift_seconds:
          // dlib's landmark jumps by several pixels from one frame to the next where its
          // answer is uncertain (a lip corner on an open mouth), and pulling on a single
          // frame's answer stepped the track by it.
          cv::Point2f& D = disagreement[i];
          D += (d[i] - p - D) * drift_alpha;
          const double ed = norm(D) / iod;
          const double tol = is_pose_point(i)                ? opt.pose_tolerance
                            : outer_lip_between_corners(i) ? opt.lip_tolerance
                                                           : opt.dlib_tolerance;
          const double excess = ed > tol ? opt.drift_gain * (ed - tol) / ed : 0.0;
          const cv::Point2f corr = D * float(excess);
          fused[i] = p + corr;
          D -= corr;
        }
      }
      if (opt.lip_edges) place_lip_middles(fused, bgr);
      if (!d.empty()) {
        dlib_offset.resize(d.size());
        for (size_t i = 0; i < d.size(); ++i) dlib_offset[i] = fused[i] - d[i];
      }
      // Drift correction: flow points pulled towards the curves of the fused landmarks.
      const render::CurvePoints c = edge_curves(fused);
      const float a = float(opt.curve_correction);
      size_t k = 0;
      for (const auto& v : c)
        for (cv::Point2f q : v) {
          dense[k] = f.dense_ok[k] ? f.dense[k] * (1 - a) + q * a : q;
          ++k;
        }
      lm = std::move(fused);
      box_c = f.box_c, box_s = f.box_s;
    } else {
      out.detected = true;
      if (!detect_and_init(bgr)) {
        prev_pyr = std::move(f.pyr);
        ++frame;
        return out;
      }
      key_pyr = f.pyr;
      key_lm = lm;
      key_height = lid_window_heights(f.pyr[0], lm, opt.flow_window);
      key_lip_middles(bgr);
    }
    out.found = true;
    out.unsmoothed = lm;
    out.landmarks.resize(lm.size());
    for (size_t i = 0; i < lm.size(); ++i) {
      if (opt.smooth) {
        out.landmarks[i].x = float(filters[2 * i](lm[i].x / iod_ref, dt) * iod_ref);
        out.landmarks[i].y = float(filters[2 * i + 1](lm[i].y / iod_ref, dt) * iod_ref);
      } else {
        out.landmarks[i] = lm[i];
      }
    }
    size_t k = 0;
    for (int c = 0; c < kNumCurves; ++c) {
      out.curves[c].assign(dense.begin() + long(k), dense.begin() + long(k + size_t(kCurves[c].samples)));
      k += size_t(kCurves[c].samples);
    }
    out.pose = estimate_pose(out.landmarks, bgr.size());
    prev_pyr = std::move(f.pyr);
    ++frame;
    return out;
  }

  TrackedFrame step(const cv::Mat& bgr) {
    Flow f = flow_to(prev_pyr, lm, dense, box_c, box_s, bgr);
    bool lost = f.lost;
    std::vector<cv::Point2f> d;
    if (tracking && !lost && ++since_predict >= opt.landmark_interval) {
      since_predict = 0;
      ++predictions;
      d = predict(bgr, f.box);
    }
    if (tracking && !lost && verify_frames > 0 && ++since_verify >= verify_frames) {
      since_verify = 0;
      const cv::Rect b = verify(bgr, f.box);
      if (b.empty()) {
        lost = true;
      } else {
        reanchor(f, b);
      }
    }
    return finish(f, d, bgr, lost);
  }

  // The shape predictor's box in the next frame (pyramid `pyr`) from the rigid landmarks'
  // flow alone, as flow_to moves it; `rigid` and the box's centre and side move on with it.
  // False where flow_to would lose the face.
  bool next_box(const std::vector<cv::Mat>& from_pyr, const std::vector<cv::Mat>& pyr, cv::Size size,
                std::vector<cv::Point2f>& rigid, cv::Point2f& c, float& side, cv::Rect& box) const {
    std::vector<cv::Point2f> from, next;
    for (int i : kRigid) from.push_back(rigid[size_t(i)]);
    std::vector<uchar> st;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(from_pyr, pyr, from, next, st, err, kWin, kLevels, kTerm);
    std::vector<int> good;
    const cv::Rect image(0, 0, size.width, size.height);
    for (size_t k = 0; k < from.size(); ++k)
      if (st[k] && image.contains(cv::Point(next[k]))) good.push_back(int(k));
    if (good.size() < 4) return false;
    const Similarity sim = fit_similarity(from, next, good);
    if (sim.scale() < 0.7 || sim.scale() > 1.4) return false;
    for (size_t k = 0; k < from.size(); ++k) rigid[size_t(kRigid[k])] = next[k];
    c = sim(c);
    side = float(side * sim.scale());
    box = square(c, side);
    return (box & image).area() >= box.area() / 2;
  }

  // Several consecutive frames at once, with the same results as step() frame by frame:
  // dlib's shape predictor (the tracker's main cost) runs on all of them in parallel, on
  // boxes moved ahead by the rigid landmarks' flow (next_box); then each frame's flow and
  // fusion run in order as in step(). Where a frame's own box differs from the one moved
  // ahead (the fusion moved the rigid landmarks across a pixel's rounding), its prediction
  // runs again on its own box. Falls back to step() around detections and verifications.
  std::vector<TrackedFrame> step_batch(std::span<const cv::Mat> frames) {
    std::vector<TrackedFrame> out;
    const size_t n = frames.size();
    bool sequential = !tracking || n < 2 || opt.landmark_interval != 1 ||
                      (verify_frames > 0 && since_verify + int64_t(n) >= verify_frames);
    std::vector<std::vector<cv::Mat>> pyr(n);
    std::vector<cv::Rect> boxes(n);
    if (!sequential) {
      std::vector<cv::Point2f> rigid = lm;
      cv::Point2f c = box_c;
      float side = box_s;
      for (size_t k = 0; k < n && !sequential; ++k) {
        pyr[k] = pyramid(frames[k]);
        sequential = !next_box(k == 0 ? prev_pyr : pyr[k - 1], pyr[k], frames[k].size(), rigid, c, side, boxes[k]);
      }
    }
    if (sequential) {
      for (const cv::Mat& m : frames) out.push_back(step(m));
      return out;
    }
    std::vector<std::vector<cv::Point2f>> d(n);
    {
      std::vector<std::future<std::vector<cv::Point2f>>> jobs;
      for (size_t k = 1; k < n; ++k)
        jobs.push_back(std::async(std::launch::async, [&, k] { return predict(frames[k], boxes[k]); }));
      d[0] = predict(frames[0], boxes[0]);
      for (size_t k = 1; k < n; ++k) d[k] = jobs[k - 1].get();
    }
    for (size_t k = 0; k < n; ++k) {
      Flow f = flow_to(prev_pyr, lm, dense, box_c, box_s, frames[k], std::move(pyr[k]));
      if (f.lost) {  // as step() does: a detection, then frame by frame
        out.push_back(finish(f, {}, frames[k], true));
        for (size_t j = k + 1; j < n; ++j) out.push_back(step(frames[j]));
        return out;
      }
      ++predictions, ++since_verify;
      if (f.box != boxes[k]) d[k] = predict(frames[k], f.box);
      out.push_back(finish(f, d[k], frames[k], false));
    }
    return out;
  }
};

Tracker::Tracker(const render::LandmarkDetector& detector, fap::Rational rate, TrackOptions options)
    : impl_(std::make_unique<Impl>(detector, rate, std::move(options))) {}
Tracker::~Tracker() = default;
Tracker::Tracker(Tracker&&) noexcept = default;
TrackedFrame Tracker::step(const cv::Mat& bgr) { return impl_->step(bgr); }
std::vector<TrackedFrame> Tracker::step(std::span<const cv::Mat> frames) { return impl_->step_batch(frames); }
int64_t Tracker::detections() const { return impl_->detections; }
int64_t Tracker::predictions() const { return impl_->predictions; }

}  // namespace feri
