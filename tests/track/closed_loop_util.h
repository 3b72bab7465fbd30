// What the closed loops share: a FAP file of made-up motion rendered with `feri render` on
// the default face and tracked back with `feri track`, and the bars each recovered FAP is
// held to (r, slope and RMS, the RMS bar well below the error of a tracker that outputs
// zeros).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/track/encode.h"
#include "feri/track/track.h"
#include "render/data_paths.h"
#include "render/deform.h"
#include "tests/track/track_test_util.h"

namespace track_test {

// A FAP file of n frames at 25 fps, frame i from fill(frame, t in seconds, ramp): ramp goes
// from 0 to 1 over the first 10 frames, so frame 0 is neutral.
template <class Fill>
fap::Stream loop_stream(const char* name, int n, Fill fill) {
  fap::Stream s;
  s.header.name = name;
  s.header.rate = {25, 1};
  s.header.rate_text = "25";
  s.header.declared = n;
  for (int i = 0; i < n; ++i) {
    fap::Frame f;
    f.number = i;
    fill(f, i / 25.0, std::min(1.0, i / 10.0));
    s.frames.push_back(f);
  }
  return s;
}

// Renders `s` on the default face with `feri render` in `d`, tracks the video with
// `feri track --neutral-frame 0` (and `track_args`) into `back`, with the pose tolerance for
// a rendered face (feri::kRenderPoseTolerance). The tests remove `d` when
// they pass, unless FERI_TEST_KEEP is set (to look at the video, the FAP files and `feri dump` of them).
inline void render_and_track(const fap::Stream& s, const fs::path& d, fap::Stream& back, const std::string& track_args = "") {
  fs::create_directories(d);
  std::ofstream(d / "in.fap") << fap::write_string(s);
  CmdResult r = run("render " + (d / "in.fap").string() + " -o " + (d / "face.mp4").string());
  ASSERT_EQ(r.status, 0) << "feri render failed: " << r.output;
  r = run("track " + (d / "face.mp4").string() + " --neutral-frame 0 -q " + render_pose_tolerance() + " " + track_args +
          " -o " + (d / "out.fap").string());
  ASSERT_EQ(r.status, 0) << r.output;
  back = fap::read_stream((d / "out.fap").string());
  ASSERT_EQ(back.frames.size(), s.frames.size());
}

// The renderer's own landmark vertices (render::Deformer) in each frame of `s` on the
// face, in the video's pixels: where a perfect tracker would find dlib's landmarks.
inline std::vector<std::vector<cv::Point2f>> renderer_landmarks(const RendererFace& rf, const fap::Stream& s) {
  const feri::render::Deformer dfm(rf.face);
  std::vector<std::vector<cv::Point2f>> out;
  for (const fap::Frame& f0 : s.frames) {
    fap::Frame f = f0;
    for (int k = 3; k <= fap::kNumFaps; ++k)
      if (!f.has(k)) f.set(k, 0);
    const auto v = dfm.deform(f);
    std::vector<cv::Point2f>& lm = out.emplace_back();
    for (int i : rf.vertex) lm.push_back(v[size_t(i)]);
  }
  return out;
}

// Landmarks of every frame of `s` (in a picture of `size`) encoded as the tracker encodes
// its own (neutral frame 0).
inline fap::Stream encode_landmarks(std::vector<std::vector<cv::Point2f>> landmarks, cv::Size size, const fap::Stream& s) {
  feri::Track t;
  t.rate = {25, 1};
  t.size = size;
  for (auto& lm : landmarks) {
    feri::TrackedFrame tf;
    tf.found = true;
    tf.landmarks = std::move(lm);
    t.frames.push_back(std::move(tf));
  }
  const feri::Encoded enc = feri::encode_track(t, 0);
  fap::Stream back = s;
  for (size_t i = 0; i < s.frames.size(); ++i) back.frames[i] = enc.frames[i];
  return back;
}

// The renderer's vertices so encoded: what the tracker reads with perfect landmarks, apart
// from the picture.
inline fap::Stream encode_renderer_landmarks(const fap::Stream& s, const RendererFace& rf = renderer_face()) {
  return encode_landmarks(renderer_landmarks(rf, s), {rf.face.photo.width, rf.face.photo.height}, s);
}

inline bool closed_loop_available(std::string& why) {
  // A renderer that does not start is a failure of the loop, never a reason to skip it
  // (the skip that follows a failure reports the test as failed).
  if (run("render --help").status != 0) {
    ADD_FAILURE() << "`feri render --help` failed: the closed loop cannot run";
    why = "`feri render --help` failed";
    return false;
  }
  if (!feri::data::find(feri::data::Item::DlibLandmarks)) {
    why = "dlib's shape predictor is absent";
    return false;
  }
  return true;
}

// A recovered series against its original: r, the least-squares slope (with an intercept),
// the RMS error, and the RMS error of a tracker that outputs zeros (the original's own RMS).
struct Recovery {
  double r = NAN, slope = NAN, rms = NAN, rms_zero = NAN;
};
inline Recovery recovery(const std::vector<double>& a, const std::vector<double>& b) {
  Recovery f;
  const double n = double(a.size());
  if (a.empty() || a.size() != b.size()) return f;
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double ab = 0, aa = 0, bb = 0, e = 0, z = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - ma) * (b[i] - mb), aa += (a[i] - ma) * (a[i] - ma), bb += (b[i] - mb) * (b[i] - mb);
    e += (a[i] - b[i]) * (a[i] - b[i]), z += a[i] * a[i];
  }
  f.r = ab / std::sqrt(aa * bb);  // NaN for a flat series: fails every bar
  f.slope = aa > 0 ? ab / aa : NAN;
  f.rms = std::sqrt(e / n);
  f.rms_zero = std::sqrt(z / n);
  return f;
}

// The share of a zero tracker's error an RMS bar may be at most: a bar at or above that
// error passes a tracker that reads nothing.
constexpr double kZeroShare = 0.6;

// One FAP's bars: the RMS error in its own units, the least slope, the least correlation.
// `zero_share` is kZeroShare but for a known shortfall, which the test names.
struct Bar {
  int fap;
  double rms;
  double min_slope;
  double min_r = 0.9;
  double zero_share = kZeroShare;
};

// Compares the recovered series of each FAP in `bars` with the original: prints r, the RMS
// error and the slope and checks them against the bars; the slope must also stay at most
// 1.25, and the RMS bar itself under its share of the zero tracker's error.
inline void expect_recovered(const fap::Stream& s, const fap::Stream& back, std::span<const Bar> bars, const char* tag) {
  for (const Bar& bar : bars) {
    const int k = bar.fap;
    std::vector<double> a, b;
    for (size_t i = 0; i < s.frames.size(); ++i) {
      ASSERT_TRUE(back.frames[i].has(k)) << "FAP " << k << " frame " << i;
      a.push_back(s.frames[i].value(k));
      b.push_back(back.frames[i].value(k));
    }
    const Recovery f = recovery(a, b);
    const char* name = fap::fap_info(k).name;
    std::printf("%s FAP %d (%s): r = %.3f, rms = %.1f units (zero tracker %.1f), slope %.2f\n", tag, k, name, f.r, f.rms,
                f.rms_zero, f.slope);
    ::testing::Test::RecordProperty(std::string(tag) + "_r_" + std::to_string(k), std::to_string(f.r));
    EXPECT_LT(bar.rms, bar.zero_share * f.rms_zero) << tag << ": FAP " << k << " " << name
                                                    << ": the RMS bar passes a tracker that outputs zeros";
    EXPECT_GE(f.r, bar.min_r) << tag << ": FAP " << k << " " << name;
    EXPECT_LE(f.rms, bar.rms) << tag << ": FAP " << k << " " << name;
    EXPECT_GE(f.slope, bar.min_slope) << tag << ": FAP " << k << " " << name;
    EXPECT_LE(f.slope, 1.25) << tag << ": FAP " << k << " " << name;
  }
}

}  // namespace track_test
