// The closed loops: FAP files rendered with `feri render` and tracked back with `feri
// track`, each FAP's recovered series against the original. Skips with a message when the
// renderer or dlib's model is absent.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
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
// The closed loop: render a FAP file with `feri render`, track it back.

namespace {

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
// `feri track --neutral-frame 0` into `back`. The tests remove `d` when they pass, unless
// FERI_TEST_KEEP is set (to look at the video, the FAP files and `feri dump` of them).
void render_and_track(const fap::Stream& s, const fs::path& d, fap::Stream& back) {
  fs::create_directories(d);
  std::ofstream(d / "in.fap") << fap::write_string(s);
  CmdResult r = run("render " + (d / "in.fap").string() + " -o " + (d / "face.mp4").string());
  ASSERT_EQ(r.status, 0) << "feri render failed: " << r.output;
  r = run("track " + (d / "face.mp4").string() + " --neutral-frame 0 -q -o " + (d / "out.fap").string());
  ASSERT_EQ(r.status, 0) << r.output;
  back = fap::read_stream((d / "out.fap").string());
  ASSERT_EQ(back.frames.size(), s.frames.size());
}

// One FAP's bars: the RMS error in its own units, the least slope, the least correlation.
struct Bar {
  int fap;
  double rms;
  double min_slope;
  double min_r = 0.9;
};

// Compares the recovered series of each FAP in `bars` with the original: prints r, the RMS
// error and the slope (least squares with an intercept) and checks them against the bars;
// the slope must also stay at most 1.25.
void expect_recovered(const fap::Stream& s, const fap::Stream& back, std::span<const Bar> bars, const char* tag) {
  for (const Bar& bar : bars) {
    const int k = bar.fap;
    std::vector<double> a, b;
    for (size_t i = 0; i < s.frames.size(); ++i) {
      ASSERT_TRUE(back.frames[i].has(k)) << "FAP " << k << " frame " << i;
      a.push_back(s.frames[i].value(k));
      b.push_back(back.frames[i].value(k));
    }
    double rms = 0;
    for (size_t i = 0; i < a.size(); ++i) rms += (a[i] - b[i]) * (a[i] - b[i]);
    rms = std::sqrt(rms / double(a.size()));
    const double c = correlation(a, b);
    const double ma = std::accumulate(a.begin(), a.end(), 0.0) / double(a.size());
    const double mb = std::accumulate(b.begin(), b.end(), 0.0) / double(b.size());
    double ab = 0, aa = 0;
    for (size_t i = 0; i < a.size(); ++i) ab += (a[i] - ma) * (b[i] - mb), aa += (a[i] - ma) * (a[i] - ma);
    const double slope = aa > 0 ? ab / aa : 0.0;
    std::printf("%s FAP %d (%s): r = %.3f, rms = %.1f units, slope %.2f\n", tag, k, fap::fap_info(k).name, c, rms, slope);
    ::testing::Test::RecordProperty(std::string(tag) + "_r_" + std::to_string(k), std::to_string(c));
    EXPECT_GE(c, bar.min_r) << "FAP " << k << " " << fap::fap_info(k).name;
    EXPECT_LE(rms, bar.rms) << "FAP " << k << " " << fap::fap_info(k).name;
    EXPECT_GE(slope, bar.min_slope) << "FAP " << k << " " << fap::fap_info(k).name;
    EXPECT_LE(slope, 1.25) << "FAP " << k << " " << fap::fap_info(k).name;
  }
}

bool closed_loop_available(std::string& why) {
  // A renderer that does not start is a failure of the loop, never a reason to skip it
  // (the skip that follows a failure reports the test as failed).
  if (run("render --help").status != 0) {
    ADD_FAILURE() << "`feri render --help` failed: the closed loop cannot run";
    why = "`feri render --help` failed";
    return false;
  }
  if (!feri::data::find(Item::DlibLandmarks)) {
    why = "dlib's shape predictor is absent";
    return false;
  }
  return true;
}

}  // namespace

TEST(ClosedLoop, RenderedFapsAreRecovered) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path d = temp_dir() / "loop";
  // 4 s at 25 fps: the jaw, the brows, the lip corners and the head move on their own
  // rhythms, at moderate, realistic amplitudes: the jaw up to 500 MNS units (the chin half
  // the mouth-nose distance down, a mouth opened for an "ah"), brows 150 ENS units, lip
  // corners stretched 120 MW units (inner 6/7 and outer 53/54 together, as every viseme and
  // expression recipe moves them), lip corners raised 250 MNS units (inner 12/13 and outer
  // 59/60 together, on their own rhythm), upper eyelids 250 IRISD units down and up, head
  // yaw 0.15 rad (8.6 degrees) and roll 0.08 rad (4.6 degrees).
  const fap::Stream s = loop_stream("closed-loop", 100, [](fap::Frame& f, double t, double ramp) {
    f.set(3, std::round(ramp * 500 * (0.5 - 0.5 * std::cos(2 * M_PI * 0.7 * t))));
    for (int b : {31, 32, 33, 34}) f.set(b, std::round(ramp * 150 * std::sin(2 * M_PI * 0.45 * t)));
    for (int c : {6, 7, 53, 54}) f.set(c, std::round(ramp * 120 * std::sin(2 * M_PI * 0.3 * t + 1)));
    for (int c : {19, 20}) f.set(c, std::round(ramp * 250 * std::sin(2 * M_PI * 0.5 * t)));
    for (int c : {12, 13, 59, 60}) f.set(c, std::round(ramp * 250 * std::sin(2 * M_PI * 0.4 * t + 0.5)));
    f.set(49, std::round(ramp * 15000 * std::sin(2 * M_PI * 0.25 * t)));
    f.set(50, std::round(ramp * 8000 * std::sin(2 * M_PI * 0.35 * t + 2)));
  });
  fap::Stream back;
  render_and_track(s, d, back);
  if (HasFatalFailure()) return;
  // Each FAP the file moves, with its RMS bar in its own units, set at 1.5 to 2 times the
  // error the tracker makes on this file (room for the encoder's and the shape predictor's
  // variation); every one must also correlate at r >= 0.9, and the slope of the recovered
  // series against the original (least squares with an intercept) must lie in
  // [min_slope, 1.25]. Where the tracker is known to fall short, the bar only guards against
  // a regression: the inner lip corners' stretch and raise (6, 12) and the eyelids (19, 20:
  // the lid landmarks sit behind the glasses' rims, and 3.1/3.2 are the mean of two lid
  // landmarks of which the renderer moves one fully and the other only through the spline).
  // What keeps the rest below 1: the one-euro smoothing (without it franck's jitter
  // doubles), and the flow window averaging a feature with the skin beside it that moves
  // less. The second loop covers the other observable FAPs.
  const Bar bars[] = {{3, 80, 0.75},      // open_jaw
                      {31, 45, 0.75},     // raise_l_i_eyebrow
                      {32, 45, 0.75},     // raise_r_i_eyebrow
                      {33, 45, 0.75},     // raise_l_m_eyebrow
                      {34, 40, 0.75},     // raise_r_m_eyebrow
                      {50, 600, 0.85},    // head_roll
                      {49, 1500, 0.9},    // head_yaw
                      {53, 30, 0.75},     // stretch_l_cornerlip_o
                      {54, 50, 0.75},     // stretch_r_cornerlip_o
                      {6, 45, 0.65},      // stretch_l_cornerlip
                      {7, 70, 0.75},      // stretch_r_cornerlip
                      {12, 100, 0.65},    // raise_l_cornerlip
                      {13, 85, 0.75},     // raise_r_cornerlip
                      {59, 130, 0.75},    // raise_l_cornerlip_o
                      {60, 70, 0.75},     // raise_r_cornerlip_o
                      {19, 170, 0.3},     // close_t_l_eyelid
                      {20, 170, 0.3}};    // close_t_r_eyelid
  expect_recovered(s, back, bars, "closed loop");
  if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}

namespace {
// The second closed loop's file: every observable FAP the first leaves still (but head
// pitch, 48: ClosedLoop.HeadPitchIsRecovered), at moderate,
// realistic amplitudes on their own rhythms, with the jaw opening so that the inner lips
// show part of the time. The head stays still (the first file covers the pose).
fap::Stream second_loop_stream() {
  return loop_stream("closed-loop-2", 100, [](fap::Frame& f, double t, double ramp) {
    auto wave = [&](double amp, double hz, double phase) { return std::round(ramp * amp * std::sin(2 * M_PI * hz * t + phase)); };
    f.set(3, std::round(ramp * 400 * (0.5 - 0.5 * std::cos(2 * M_PI * 0.6 * t))));
    // Lips: each inner point with its outer counterpart (the lip moves as a whole), MNS units.
    for (int k : {4, 51}) f.set(k, wave(120, 0.55, 0.3));  // upper middle down
    for (int k : {5, 52}) f.set(k, wave(150, 0.8, 1.2));   // lower middle up
    for (int k : {8, 55}) f.set(k, wave(100, 0.45, 2.0));  // upper left midpoint down
    for (int k : {9, 56}) f.set(k, wave(100, 0.65, 0.8));  // upper right midpoint down
    for (int k : {10, 57}) f.set(k, wave(120, 0.5, 2.5));  // lower left midpoint up
    for (int k : {11, 58}) f.set(k, wave(120, 0.7, 1.7));  // lower right midpoint up
    f.set(15, wave(80, 0.35, 0.5));                         // jaw shift, MW
    f.set(21, wave(150, 0.6, 1.0));                         // lower eyelids up, IRISD
    f.set(22, wave(150, 0.75, 2.0));
    f.set(35, wave(150, 0.4, 1.5));                         // outer brows up, ENS
    f.set(36, wave(150, 0.55, 0.2));
    for (int k : {37, 38}) f.set(k, wave(80, 0.3, 1.0));    // brows squeezed together, ES
    for (int k : {61, 62}) f.set(k, wave(60, 0.5, 2.0));    // nostrils wider, ENS
    f.set(63, wave(60, 0.45, 0.7));                         // nose tip up
    f.set(64, wave(60, 0.65, 2.2));                         // nose tip to the face's right
  });
}
const int kSecondLoopFaps[] = {3, 4, 51, 5, 52, 8, 55, 9, 56, 10, 57, 11, 58, 15, 21, 22, 35, 36, 37, 38, 61, 62, 63, 64};

// `s` on the default face: the renderer's own landmark vertices (render::Deformer), encoded
// as the tracker encodes its landmarks (neutral frame 0).
fap::Stream encode_renderer_landmarks(const fap::Stream& s) {
  const auto [face, vertex] = renderer_face();
  const feri::render::Deformer dfm(face);
  feri::Track t;
  t.rate = {25, 1};
  t.size = {face.photo.width, face.photo.height};
  for (const fap::Frame& f0 : s.frames) {
    fap::Frame f = f0;
    for (int k = 3; k <= fap::kNumFaps; ++k)
      if (!f.has(k)) f.set(k, 0);
    const auto out = dfm.deform(f);
    feri::TrackedFrame tf;
    tf.found = true;
    for (int v : vertex) tf.landmarks.push_back(out[size_t(v)]);
    t.frames.push_back(tf);
  }
  const feri::Encoded enc = feri::encode_track(t, 0);
  fap::Stream back = s;
  for (size_t i = 0; i < s.frames.size(); ++i) back.frames[i] = enc.frames[i];
  return back;
}
}  // namespace

// The renderer's own landmark vertices, encoded as the tracker encodes its landmarks: what
// the tracker reads with perfect landmarks, apart from the picture. Every FAP of the second
// file is in the geometry; the lower lids read least (3.3/3.4 are the mean of two lid
// landmarks of which the renderer moves one fully and the other only through the spline).
TEST(ClosedLoop, RendererLandmarksEncodeBack) {
  if (!feri::data::find(Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent (default face)";
  const fap::Stream s = second_loop_stream();
  const fap::Stream back = encode_renderer_landmarks(s);
  std::vector<Bar> bars;
  for (int k : kSecondLoopFaps) bars.push_back({k, 45, 0.7, 0.95});
  expect_recovered(s, back, bars, "renderer landmarks");
}

TEST(ClosedLoop, EveryObservableFapIsRecovered) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path d = temp_dir() / "loop2";
  const fap::Stream s = second_loop_stream();
  fap::Stream back;
  render_and_track(s, d, back);
  if (HasFatalFailure()) return;
  // Bars as in the first closed loop. The inner lips (4, 5, 8-11) move towards their lips'
  // bodies (feri::move_towards_lip_bodies), which this file moves with them: where the lips
  // meet or press past each other the picture shows only the contact line, and where they
  // part the inner edges read off the rendered vertices, most on the lower lip, whose inner
  // part (the photo's line of contact stretched open) reads as not lip in refine_inner_lips'
  // colours. ClosedLoop.InnerLipsApartFromTheOuterOnes holds what remains when they do not
  // move together. Where the tracker falls short, the bars only guard against a regression:
  //  - The lower lids' slopes (21, 22, about a pixel of motion on this face): the lid
  //    landmarks and the one-euro smoothing of so small a motion. Their r and shift_jaw's
  //    (15) rest on the stabilisation, the head being still in this file.
  //  - The slopes below 0.75 (brows, nose, the upper lip): the flow window averaging a
  //    feature with skin beside it that moves less, as in the first loop. The nose keeps the
  //    15 px window because franck's real frames are reproduced better with it.
  const Bar bars[] = {{3, 30, 0.75},          // open_jaw
                      {4, 60, 0.45},          // lower_t_midlip
                      {51, 50, 0.55},         // lower_t_midlip_o
                      {5, 85, 0.45},          // raise_b_midlip
                      {52, 85, 0.45},         // raise_b_midlip_o
                      {8, 50, 0.45},          // lower_t_lip_lm
                      {55, 50, 0.55},         // lower_t_lip_lm_o
                      {9, 50, 0.45},          // lower_t_lip_rm
                      {56, 50, 0.5},          // lower_t_lip_rm_o
                      {10, 50, 0.6},          // raise_b_lip_lm
                      {57, 35, 0.7},          // raise_b_lip_lm_o
                      {11, 55, 0.6},          // raise_b_lip_rm
                      {58, 30, 0.75},         // raise_b_lip_rm_o
                      {15, 20, 0.75},         // shift_jaw
                      {21, 120, 0.2},         // close_b_l_eyelid
                      {22, 120, 0.2},         // close_b_r_eyelid
                      {35, 40, 0.65},         // raise_l_o_eyebrow
                      {36, 35, 0.75},         // raise_r_o_eyebrow
                      {37, 30, 0.6},          // squeeze_l_eyebrow
                      {38, 30, 0.6},          // squeeze_r_eyebrow
                      {61, 45, 0.3},          // stretch_l_nose
                      {62, 50, 0.2},          // stretch_r_nose
                      {63, 35, 0.45},         // raise_nose
                      {64, 35, 0.45}};        // bend_nose
  expect_recovered(s, back, bars, "closed loop 2");
  if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}

// The second file's lips with the inner and the outer points apart, as lips that thicken
// and thin do: the inner lips alone (the outer still), then the outer lips alone. The
// inner lips lean on their lips' bodies (feri::move_towards_lip_bodies), which the second file
// moves with them; here the bars guard what the picture alone still shows of them.
TEST(ClosedLoop, InnerLipsApartFromTheOuterOnes) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const int inner[] = {4, 5, 8, 9, 10, 11}, outer[] = {51, 52, 55, 56, 57, 58};
  auto without = [](std::span<const int> faps) {
    fap::Stream s = second_loop_stream();
    for (fap::Frame& f : s.frames)
      for (int k : faps) f.mask.reset(size_t(k - 1)), f.v[size_t(k - 1)] = 0;
    return s;
  };
  {
    const fs::path d = temp_dir() / "loop-inner";
    const fap::Stream s = without(outer);
    fap::Stream back;
    render_and_track(s, d, back);
    if (HasFatalFailure()) return;
    // The picture weighs 0.35 against the lips' bodies, so the inner lips read about that
    // share of what the picture shows of them. The upper midpoints (8, 9) read a tenth of
    // their motion, so their r is mostly the pose's sub-pixel jitter (the outer eye corners
    // weigh 0.3 in the pose fit, NeutralPose::fit).
    const Bar bars[] = {{4, 110, 0.05, 0.6}, {5, 120, 0.15, 0.55}, {8, 90, 0.05, 0.5},
                        {9, 95, 0.05, 0.35}, {10, 95, 0.15, 0.65}, {11, 95, 0.15, 0.55}};
    expect_recovered(s, back, bars, "inner lips alone");
    if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
  }
  {
    const fs::path d = temp_dir() / "loop-outer";
    const fap::Stream s = without(inner);
    fap::Stream back;
    render_and_track(s, d, back);
    if (HasFatalFailure()) return;
    const Bar bars[] = {{51, 60, 0.5}, {52, 70, 0.45}, {55, 50, 0.5}, {56, 50, 0.5}, {57, 40, 0.7}, {58, 30, 0.7}};
    expect_recovered(s, back, bars, "outer lips alone");
    // The inner lips, still in the file, follow their bodies partly.
    const std::pair<int, double> still[] = {{4, 45}, {5, 60}, {8, 35}, {9, 50}, {10, 75}, {11, 65}};
    for (const auto& [k, bar] : still) {
      double rms = 0;
      for (const fap::Frame& f : back.frames) rms += f.value(k) * f.value(k);
      rms = std::sqrt(rms / double(back.frames.size()));
      std::printf("outer lips alone: still FAP %d (%s): rms %.1f units\n", k, fap::fap_info(k).name, rms);
      EXPECT_LE(rms, bar) << "FAP " << k << " " << fap::fap_info(k).name;
    }
    if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
  }
}

// Head pitch (48), which neither file above moves: the head nods 0.1 rad (5.7 degrees)
// down and up while the jaw opens on its own rhythm. Bars as in the first closed loop.
TEST(ClosedLoop, HeadPitchIsRecovered) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path d = temp_dir() / "loop3";
  const fap::Stream s = loop_stream("closed-loop-3", 100, [](fap::Frame& f, double t, double ramp) {
    f.set(48, std::round(ramp * 10000 * std::sin(2 * M_PI * 0.3 * t + 0.5)));
    f.set(3, std::round(ramp * 400 * (0.5 - 0.5 * std::cos(2 * M_PI * 0.55 * t))));
  });
  fap::Stream back;
  render_and_track(s, d, back);
  if (HasFatalFailure()) return;
  // The stabilisation undoes the nod through the template's depths (encode_track), so the
  // jaw reads its own motion, not the chin's parallax against the rigid points.
  const Bar bars[] = {{48, 1000, 0.9},   // head_pitch
                      {3, 50, 0.8}};     // open_jaw under the nod
  expect_recovered(s, back, bars, "closed loop 3");
  if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}

// Other tools' FAP files (../shared/conformance/fap, when present) through the same loop:
// real expression and speech streams, faster and less regular than the sinusoids above (the
// jaw of xface's anger opens 25 -> 314 units in two frames). Files of at least 25 frames
// per second and 40 frames; FAPs that the file moves (standard deviation at least 20 units)
// and the tracker observes. Each FAP's r is printed; the guards hold what is measured
// (regression guards, not the bar), see the figures below.
TEST(ClosedLoop, OtherToolsFapFiles) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path shared = fs::path(FERI_SHARED_DIR) / "conformance" / "fap";
  if (!fs::is_directory(shared))
    GTEST_SKIP() << shared << " is absent (no ../shared on this machine): other tools' FAP files skipped";
  const std::bitset<fap::kNumFaps> obs = feri::observable_faps();
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(shared))
    if (e.path().extension() == ".fap") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  int looped = 0;
  std::map<int, std::vector<double>> rs;  // FAP -> r per file
  for (const fs::path& p : files) {
    fap::Stream s;
    try {
      s = fap::read_stream(p.string());
    } catch (const std::exception&) {
      continue;  // the conformance set may hold files that are meant to be refused
    }
    if (s.header.rate.num < 25 * s.header.rate.den || s.frames.size() < 40) continue;
    std::string name = p.stem().string();  // a directory name the commands need not quote
    for (char& c : name)
      if (!std::isalnum(static_cast<unsigned char>(c))) c = '-';
    const fs::path d = temp_dir() / ("other-" + name);
    fap::Stream back;
    render_and_track(s, d, back);
    if (HasFatalFailure()) return;
    ++looped;
    std::string line = p.filename().string() + ":";
    for (int k = 1; k <= fap::kNumFaps; ++k) {
      if (!obs.test(size_t(k - 1))) continue;
      std::vector<double> a, b;
      for (size_t i = 0; i < s.frames.size(); ++i)
        if (s.frames[i].has(k) && back.frames[i].has(k)) a.push_back(s.frames[i].value(k)), b.push_back(back.frames[i].value(k));
      if (a.size() < s.frames.size() / 2) continue;
      const double m = std::accumulate(a.begin(), a.end(), 0.0) / double(a.size());
      double v = 0;
      for (double x : a) v += (x - m) * (x - m);
      if (std::sqrt(v / double(a.size())) < 20) continue;
      const double r = correlation(a, b);
      rs[k].push_back(r);
      char buf[32];
      std::snprintf(buf, sizeof buf, " %d:%.2f", k, r);
      line += buf;
    }
    std::printf("other tools' FAP file %s\n", line.c_str());
    if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
  }
  if (looped == 0) GTEST_SKIP() << shared << " has no FAP file of 25 frames/s and 40 frames";
  // The guards sit a little below the least r over xface's four files (regression guards).
  // FAPs without one fall short of them: the corners' stretch (53, 54) and the lower outer
  // lip (52, 57, 58), which the flow loses on a lip pulled down fast (it fails its check and
  // dlib's landmark follows only part of the motion). Head pitch reads least of the pose: a
  // nod is little differential motion in the image.
  const std::map<int, double> guards = {{3, 0.85},  {4, 0.8},   {5, 0.35},  {8, 0.8},   {9, 0.8},   {10, 0.4},
                                        {11, 0.4},  {19, 0.8},  {20, 0.8},  {21, 0.45}, {22, 0.6},  {31, 0.95},
                                        {32, 0.95}, {33, 0.95}, {34, 0.95}, {37, 0.95}, {38, 0.95}, {48, 0.55},
                                        {49, 0.85}, {50, 0.95}, {51, 0.8},  {55, 0.75}, {56, 0.8},  {59, 0.9},
                                        {60, 0.7}};
  for (const auto& [k, v] : rs) {
    const double least = *std::min_element(v.begin(), v.end());
    std::printf("other tools' FAP files, FAP %d (%s): least r %.2f over %zu files\n", k, fap::fap_info(k).name, least, v.size());
    if (auto g = guards.find(k); g != guards.end()) {
      EXPECT_GE(least, g->second) << "FAP " << k << " " << fap::fap_info(k).name;
    }
  }
}

namespace {
// The head alone: it nods up to 0.2 rad down and up (FAP 48), turns 0.12 rad (49) and
// rolls 0.06 rad (50) on their own rhythms, the face still. A nod with the face still
// must read as a nod: every expression FAP near 0.
fap::Stream head_alone_stream() {
  return loop_stream("head-alone", 100, [](fap::Frame& f, double t, double ramp) {
    f.set(48, std::round(ramp * 20000 * std::sin(2 * M_PI * 0.3 * t + 0.5)));
    f.set(49, std::round(ramp * 12000 * std::sin(2 * M_PI * 0.2 * t + 1.5)));
    f.set(50, std::round(ramp * 6000 * std::sin(2 * M_PI * 0.25 * t)));
  });
}
// Prints the RMS of each observable expression FAP's reading (its truth is 0) and expects
// it under `bar` units; returns the largest.
double expect_still(const fap::Stream& back, double bar, const char* tag) {
  const std::bitset<fap::kNumFaps> obs = feri::observable_faps();
  const fap::FapGroup& head = fap::fap_group(fap::kHeadGroup);
  double worst = 0;
  for (int k = 1; k <= fap::kNumFaps; ++k) {
    if (!obs.test(size_t(k - 1)) || (k >= head.first && k <= head.last)) continue;
    double rms = 0;
    for (const fap::Frame& f : back.frames) rms += f.value(k) * f.value(k);
    rms = std::sqrt(rms / double(back.frames.size()));
    worst = std::max(worst, rms);
    std::printf("%s: still FAP %d (%s): rms %.1f units\n", tag, k, fap::fap_info(k).name, rms);
    EXPECT_LE(rms, bar) << tag << ": FAP " << k << " " << fap::fap_info(k).name << " moves with the head";
  }
  return worst;
}
}  // namespace

// The encoder's half: the renderer's own landmark vertices under head motion alone, encoded
// as the tracker encodes its landmarks. The pose is undone through the template's depths,
// pitch included, so nothing of the head may reach the expression FAPs.
TEST(ClosedLoop, HeadAloneEncodesAsHeadAlone) {
  if (!feri::data::find(Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent (default face)";
  const fap::Stream s = head_alone_stream();
  const fap::Stream back = encode_renderer_landmarks(s);
  expect_still(back, 10, "head alone, renderer landmarks");
  const Bar bars[] = {{48, 500, 0.95, 0.99}, {49, 500, 0.95, 0.99}, {50, 300, 0.95, 0.99}};
  expect_recovered(s, back, bars, "head alone, renderer landmarks");
}

// The whole loop: the head alone rendered and tracked back.
TEST(ClosedLoop, HeadAloneTracksAsHeadAlone) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path d = temp_dir() / "loop-head";
  const fap::Stream s = head_alone_stream();
  fap::Stream back;
  render_and_track(s, d, back);
  if (HasFatalFailure()) return;
  // What the picture adds: dlib pulls the chin (open_jaw, shift_jaw and the lower lip with
  // it) towards where its frontal prior puts it on the turned head, and the inner lips
  // read off on the nodded mouth; the bar guards that from growing.
  expect_still(back, 230, "head alone");
  const Bar bars[] = {{48, 700, 0.9}, {49, 800, 0.9}, {50, 400, 0.9}};
  expect_recovered(s, back, bars, "head alone");
  if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}
