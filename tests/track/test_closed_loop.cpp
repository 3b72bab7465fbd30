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
#include "tests/track/closed_loop_util.h"
#include "tests/track/track_test_util.h"

namespace fs = std::filesystem;
using feri::data::Item;
using namespace track_test;

namespace {
// The first closed loop's file.
fap::Stream first_loop_stream() {
  // 4 s at 25 fps: the jaw, the brows, the lip corners and the head move on their own
  // rhythms, at moderate, realistic amplitudes: the jaw up to 500 MNS units (the chin half
  // the mouth-nose distance down, a mouth opened for an "ah"), brows 150 ENS units, lip
  // corners stretched 120 MW units (inner 6/7 and outer 53/54 together, as every viseme and
  // expression recipe moves them), lip corners raised 250 MNS units (inner 12/13 and outer
  // 59/60 together, on their own rhythm), upper eyelids 250 IRISD units down and up, head
  // yaw 0.15 rad (8.6 degrees) and roll 0.08 rad (4.6 degrees).
  return loop_stream("closed-loop", 100, [](fap::Frame& f, double t, double ramp) {
    f.set(3, std::round(ramp * 500 * (0.5 - 0.5 * std::cos(2 * M_PI * 0.7 * t))));
    for (int b : {31, 32, 33, 34}) f.set(b, std::round(ramp * 150 * std::sin(2 * M_PI * 0.45 * t)));
    for (int c : {6, 7, 53, 54}) f.set(c, std::round(ramp * 120 * std::sin(2 * M_PI * 0.3 * t + 1)));
    for (int c : {19, 20}) f.set(c, std::round(ramp * 250 * std::sin(2 * M_PI * 0.5 * t)));
    for (int c : {12, 13, 59, 60}) f.set(c, std::round(ramp * 250 * std::sin(2 * M_PI * 0.4 * t + 0.5)));
    f.set(49, std::round(ramp * 15000 * std::sin(2 * M_PI * 0.25 * t)));
    f.set(50, std::round(ramp * 8000 * std::sin(2 * M_PI * 0.35 * t + 2)));
  });
}
}  // namespace

TEST(ClosedLoop, RenderedFapsAreRecovered) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path d = temp_dir() / "loop";
  const fap::Stream s = first_loop_stream();
  fap::Stream back;
  render_and_track(s, d, back);
  if (HasFatalFailure()) return;
  // Each FAP the file moves, with its RMS bar in its own units at about 1.4 times the error
  // the tracker makes on this file and under 0.6 of a zero tracker's (closed_loop_util.h);
  // every one must also correlate at r >= 0.9, and the slope of the recovered series
  // against the original must lie in [min_slope, 1.25], the floors a little under what is
  // reached. The upper lids (19, 20) fall short of a slope of 1: the renderer moves
  // 3.1/3.2's two lid landmarks about 0.8 of the FAP (one fully, the other through the
  // spline: RendererLandmarksEncodeBack), the tracker reads 0.8-1 of that
  // (TrackerOnRenderer.LidsAndBrowsFollowTheMesh), and the brows, raised on their own rhythm,
  // lift the skin in the lids' flow windows by a little more than the tracker takes off.
  // The second loop covers the other observable FAPs, test_closed_loop_speech.cpp the
  // rate of speech.
  const Bar bars[] = {{3, 40, 0.85},               // open_jaw
                      {31, 25, 0.8},               // raise_l_i_eyebrow
                      {32, 20, 0.8},               // raise_r_i_eyebrow
                      {33, 20, 0.85},              // raise_l_m_eyebrow
                      {34, 20, 0.8},               // raise_r_m_eyebrow
                      {50, 410, 0.9},              // head_roll
                      {49, 1720, 0.9},             // head_yaw
                      {53, 30, 0.75},              // stretch_l_cornerlip_o
                      {54, 25, 0.8},               // stretch_r_cornerlip_o
                      {6, 40, 0.75},               // stretch_l_cornerlip
                      {7, 50, 0.8},                // stretch_r_cornerlip
                      {12, 60, 0.7},               // raise_l_cornerlip
                      {13, 60, 0.75},              // raise_r_cornerlip
                      {59, 55, 0.8},               // raise_l_cornerlip_o
                      {60, 45, 0.8},               // raise_r_cornerlip_o
                      {19, 90, 0.6},               // close_t_l_eyelid
                      {20, 95, 0.55}};             // close_t_r_eyelid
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

}  // namespace

// The renderer's own landmark vertices, encoded as the tracker encodes its landmarks: what
// the tracker reads with perfect landmarks, apart from the picture. Every FAP of the second
// file is in the geometry; the lids read least (3.1-3.4 are the mean of two lid landmarks
// of which the renderer moves one fully and the other only through the spline).
TEST(ClosedLoop, RendererLandmarksEncodeBack) {
  if (!feri::data::find(Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent (default face)";
  const fap::Stream s = second_loop_stream();
  const fap::Stream back = encode_renderer_landmarks(s);
  // The geometry gives back every FAP within a few units (bars at 10), the lids at about
  // three quarters of their motion.
  std::vector<Bar> bars;
  for (int k : kSecondLoopFaps) bars.push_back(k == 21 || k == 22 ? Bar{k, 40, 0.7, 0.95} : Bar{k, 10, 0.95, 0.99});
  expect_recovered(s, back, bars, "renderer landmarks");
  // The first file's upper lids and brows, under the head's turn and roll.
  const fap::Stream s1 = first_loop_stream();
  const fap::Stream back1 = encode_renderer_landmarks(s1);
  std::vector<Bar> bars1;
  for (int k : {19, 20, 31, 32, 33, 34}) bars1.push_back(k == 19 || k == 20 ? Bar{k, 48, 0.75, 0.99} : Bar{k, 15, 0.95, 0.99});
  expect_recovered(s1, back1, bars1, "renderer landmarks, first file");
}

// A regression guard on the second file (its bars hold what is reached, a few short of
// the goals, named below), not a proof that every FAP is recovered.
TEST(ClosedLoop, SecondFileHoldsWhatIsReached) {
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
  //  - The lower lip's left midpoint (57, and 10 that leans on it), which flows from the
  //    key frame (Tracker::flow_from_key_frame) and, moving on its own here, reads about
  //    two thirds of its motion.
  //  - The nostrils (61, 62) read only part of their motion, their errors above 0.6 of a
  //    zero tracker's.
  //  - The slopes below 0.75 (the upper lip, the brows' squeeze, the nose): the flow window
  //    averaging a feature with skin beside it that moves less. The nose keeps the 15 px
  //    window because franck's real frames are reproduced better with it.
  const Bar bars[] = {{3, 25, 0.9},                // open_jaw
                      {4, 42, 0.65},               // lower_t_midlip
                      {51, 25, 0.8},               // lower_t_midlip_o
                      {5, 61, 0.55, 0.85},         // raise_b_midlip
                      {52, 61, 0.6},               // raise_b_midlip_o
                      {8, 38, 0.5, 0.85},          // lower_t_lip_lm
                      {55, 35, 0.6},               // lower_t_lip_lm_o
                      {9, 39, 0.5},                // lower_t_lip_rm
                      {56, 35, 0.6},               // lower_t_lip_rm_o
                      {10, 58, 0.55, 0.85, 0.75},  // raise_b_lip_lm (shortfall)
                      {57, 50, 0.58, 0.85},        // raise_b_lip_lm_o
                      {11, 47, 0.7, 0.85},         // raise_b_lip_rm
                      {58, 25, 0.75},              // raise_b_lip_rm_o
                      {15, 12, 0.85},              // shift_jaw
                      {21, 56, 0.55},              // close_b_l_eyelid
                      {22, 54, 0.6},               // close_b_r_eyelid
                      {35, 25, 0.75},              // raise_l_o_eyebrow
                      {36, 25, 0.75},              // raise_r_o_eyebrow
                      {37, 25, 0.65},              // squeeze_l_eyebrow
                      {38, 20, 0.7},               // squeeze_r_eyebrow
                      {61, 35, 0.3, 0.9, 0.9},     // stretch_l_nose (shortfall)
                      {62, 40, 0.25, 0.9, 1.0},    // stretch_r_nose (shortfall)
                      {63, 25, 0.5},               // raise_nose
                      {64, 24, 0.6}};              // bend_nose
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
    // share of what the picture shows of them, and their errors stay near a zero tracker's:
    // every bar here is a shortfall, a regression guard. The upper midpoints (8, 9) read a
    // tenth of their motion, so their r is mostly the pose's sub-pixel jitter (the outer eye
    // corners weigh 0.3 in the pose fit, NeutralPose::fit).
    const Bar bars[] = {{4, 95, 0.1, 0.65, 1.2},  {5, 110, 0.2, 0.6, 1.1},  {8, 80, 0.05, 0.45, 1.3},
                        {9, 85, 0.05, 0.35, 1.3}, {10, 85, 0.25, 0.65, 1.1}, {11, 85, 0.25, 0.55, 1.1}};
    expect_recovered(s, back, bars, "inner lips alone");
    if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
  }
  {
    const fs::path d = temp_dir() / "loop-outer";
    const fap::Stream s = without(inner);
    fap::Stream back;
    render_and_track(s, d, back);
    if (HasFatalFailure()) return;
    const Bar bars[] = {{51, 30, 0.72}, {52, 61, 0.6}, {55, 38, 0.55}, {56, 40, 0.6}, {57, 35, 0.75}, {58, 20, 0.8}};
    expect_recovered(s, back, bars, "outer lips alone");
    // The inner lips, still in the file, follow their bodies partly (the upper one the more
    // for its outer middle, 51, being read at its size).
    const std::pair<int, double> still[] = {{4, 50}, {5, 60}, {8, 35}, {9, 50}, {10, 75}, {11, 65}};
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
                      {3, 45, 0.85}};    // open_jaw under the nod
  expect_recovered(s, back, bars, "closed loop 3");
  if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}

// Other tools' FAP files (../shared/conformance/fap, when present) through the same loop:
// real expression and speech streams, faster and less regular than the sinusoids above (the
// jaw of xface's anger opens 25 -> 314 units in two frames). Files of at least 25 frames
// per second and 40 frames; FAPs that the file moves (standard deviation at least 20 units)
// and the tracker observes. Every file must be read or refused as counted below, every FAP
// the file moves must come back in every frame and with a finite r. Each FAP's r and slope
// are printed; the guards hold what is measured (regression guards, not the bar).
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
  int looped = 0, refused = 0, short_or_slow = 0;
  std::map<int, std::vector<Recovery>> got;  // FAP -> figures per file
  for (const fs::path& p : files) {
    fap::Stream s;
    try {
      s = fap::read_stream(p.string());
    } catch (const std::exception& e) {
      std::printf("other tools' FAP file %s: refused (%s)\n", p.filename().c_str(), e.what());
      ++refused;  // the conformance set holds files that are meant to be refused
      continue;
    }
    if (s.header.rate.num < 25 * s.header.rate.den || s.frames.size() < 40) {
      ++short_or_slow;
      continue;
    }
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
      int missing = 0;
      for (size_t i = 0; i < s.frames.size(); ++i) {
        if (!s.frames[i].has(k)) continue;
        a.push_back(s.frames[i].value(k));
        if (back.frames[i].has(k)) b.push_back(back.frames[i].value(k));
        else ++missing, b.push_back(0);
      }
      if (a.size() < s.frames.size() / 2) continue;
      const double m = std::accumulate(a.begin(), a.end(), 0.0) / double(a.size());
      double v = 0;
      for (double x : a) v += (x - m) * (x - m);
      if (std::sqrt(v / double(a.size())) < 20) continue;
      EXPECT_EQ(missing, 0) << p.filename() << ": FAP " << k << " missing from " << missing << " tracked frames";
      const Recovery f = recovery(a, b);
      EXPECT_TRUE(std::isfinite(f.r) && std::isfinite(f.slope)) << p.filename() << ": FAP " << k << " r " << f.r;
      got[k].push_back(f);
      char buf[48];
      std::snprintf(buf, sizeof buf, " %d:%.2f/%.2f", k, f.r, f.slope);
      line += buf;
    }
    std::printf("other tools' FAP file %s (FAP:r/slope)\n", line.c_str());
    if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
  }
  std::printf("other tools' FAP files: %zu, %d looped, %d refused, %d too short or slow\n", files.size(), looped, refused,
              short_or_slow);
  // The set as it is: a file that stops being read, or stops qualifying, must be noticed.
  EXPECT_EQ(files.size(), 11u) << shared;
  EXPECT_EQ(looped, 4) << shared;
  EXPECT_EQ(refused, 0) << shared;
  // The guards, FAP -> {r, slope}, sit a little below the least r and the least slope over
  // the files (regression guards). The lower outer lip (52, 57, 58) has none: the flow
  // loses it on a lip pulled down fast (it drifts, and dlib's landmark follows only part of
  // the motion), down to r near 0. The lower inner lip (5, 10, 11) reads less than half its
  // motion (5 next to nothing on xface's fear, whose lip is pulled down far at once), the
  // upper lids about two thirds. Head pitch reads least of the pose: a nod is little
  // differential motion in the image.
  const std::map<int, std::pair<double, double>> guards = {
      {3, {0.95, 0.90}}, {4, {0.70, 0.90}}, {5, {0.15, 0.05}}, {6, {0.80, 0.95}}, {7, {0.65, 0.95}},
      {8, {0.75, 0.85}}, {9, {0.70, 0.70}}, {10, {0.25, 0.20}}, {11, {0.40, 0.20}}, {12, {0.75, 0.95}},
      {13, {0.70, 1.10}}, {19, {0.92, 0.60}}, {20, {0.88, 0.52}}, {21, {0.90, 0.90}}, {22, {0.90, 0.90}},
      {31, {0.95, 0.75}}, {32, {0.95, 0.75}}, {33, {0.95, 0.80}}, {34, {0.95, 0.80}}, {37, {0.95, 0.65}},
      {38, {0.95, 0.70}}, {48, {0.55, 1.10}}, {49, {0.85, 0.75}}, {50, {0.95, 0.95}}, {51, {0.95, 0.65}},
      {53, {0.85, 0.80}}, {54, {0.65, 1.00}}, {55, {0.80, 0.65}}, {56, {0.90, 0.65}}, {59, {0.95, 0.90}},
      {60, {0.75, 0.75}}};
  for (const auto& [k, v] : got) {
    double least_r = 1, least_slope = 10;
    for (const Recovery& f : v) least_r = std::min(least_r, f.r), least_slope = std::min(least_slope, f.slope);
    std::printf("other tools' FAP files, FAP %d (%s): least r %.2f, least slope %.2f over %zu files\n", k,
                fap::fap_info(k).name, least_r, least_slope, v.size());
    if (auto g = guards.find(k); g != guards.end()) {
      EXPECT_GE(least_r, g->second.first) << "FAP " << k << " " << fap::fap_info(k).name;
      EXPECT_GE(least_slope, g->second.second) << "FAP " << k << " " << fap::fap_info(k).name << ": slope";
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
