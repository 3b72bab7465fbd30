// The closed loop at the rate of speech: the jaw, the lips and the upper lids at 2 and 4 Hz
// (syllables come at 3-6 a second), rendered with `feri render` and tracked back with
// `feri track`. The loops of test_closed_loop.cpp move at 0.25-0.8 Hz, where a tracker that
// smooths too much still reads r near 1; here the slope and the RMS error tell whether the
// motion comes back at its size. Skips with a message when dlib's model is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "tests/track/closed_loop_util.h"
#include "tests/track/track_test_util.h"

using namespace track_test;

namespace {

// 4 s at 25 fps, each group on its own rhythm near `hz`: the jaw up to 400 MNS units, the
// lip corners stretched 120 MW units (inner and outer together), the lower and the upper lip
// middles 150 and 120 MNS units (inner and outer together), the upper lids 250 IRISD units
// down and up.
fap::Stream speech_stream(double hz) {
  return loop_stream("closed-loop-speech", 100, [hz](fap::Frame& f, double t, double ramp) {
    auto wave = [&](double amp, double rate, double phase) {
      return std::round(ramp * amp * std::sin(2 * M_PI * rate * hz * t + phase));
    };
    f.set(3, std::round(ramp * 400 * (0.5 - 0.5 * std::cos(2 * M_PI * hz * t))));
    for (int k : {6, 7, 53, 54}) f.set(k, wave(120, 0.8, 1));
    for (int k : {5, 52}) f.set(k, wave(150, 1.1, 1.2));
    for (int k : {4, 51}) f.set(k, wave(120, 0.9, 0.3));
    for (int k : {19, 20}) f.set(k, wave(250, 0.95, 0));
  });
}

void speech_loop(double hz, std::span<const Bar> bars) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path d = temp_dir() / ("loop-speech-" + std::to_string(int(hz)));
  const fap::Stream s = speech_stream(hz);
  fap::Stream back;
  render_and_track(s, d, back);
  if (::testing::Test::HasFatalFailure()) return;
  const std::string tag = "speech " + std::to_string(int(hz)) + " Hz";
  expect_recovered(s, back, bars, tag.c_str());
  if (!::testing::Test::HasFailure() && !std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}

}  // namespace

// The bars: the RMS at 1.3-1.6 times what is reached, under 0.6 of a zero tracker's error;
// the slopes a little under what is reached. Where the tracker falls short the bar names
// the share of the zero tracker's error it is held to instead, as a regression guard:
//  - The upper lids (19, 20) read about 0.7 of their motion: the renderer moves 3.1/3.2's two
//    lid landmarks about 0.8 of the FAP, and the tracker reads 0.8-1 of that, at slow rates
//    too (geometry and the picture, not speed; TrackerOnRenderer.LidsAndBrowsFollowTheMesh).
//  - The upper inner lip's middle (4) reads part of its motion: its edge over the teeth
//    (62) reads about half of the dent, and encoding weighs it against the outer middle's
//    motion (move_towards_lip_bodies).
//  - At 4 Hz the corners read only part of theirs: the left corner's flow (54) slips off
//    the corner and stays off, inside dlib's tolerance (flowing the corners from the key
//    frame too keeps it on, but reads real motion worse: RoundTripReal).
TEST(ClosedLoopSpeech, At2Hz) {
  const Bar bars[] = {{3, 20, 0.88},              // open_jaw
                      {6, 30, 0.75},              // stretch_l_cornerlip
                      {7, 35, 0.75},              // stretch_r_cornerlip
                      {53, 35, 0.75},             // stretch_l_cornerlip_o
                      {54, 25, 0.75},             // stretch_r_cornerlip_o
                      {5, 46, 0.75},              // raise_b_midlip
                      {52, 25, 0.88},             // raise_b_midlip_o
                      {4, 46, 0.63},              // lower_t_midlip
                      {51, 20, 0.82},             // lower_t_midlip_o
                      {19, 65, 0.65},             // close_t_l_eyelid
                      {20, 80, 0.6}};             // close_t_r_eyelid
  speech_loop(2, bars);
}

TEST(ClosedLoopSpeech, At4Hz) {
  const Bar bars[] = {{3, 24, 0.88},              // open_jaw
                      {6, 45, 0.6},               // stretch_l_cornerlip
                      {7, 60, 0.5, 0.8, 0.8},     // stretch_r_cornerlip (shortfall)
                      {53, 55, 0.6, 0.9, 0.7},    // stretch_l_cornerlip_o (shortfall)
                      {54, 48, 0.7},              // stretch_r_cornerlip_o
                      {5, 46, 0.77},              // raise_b_midlip
                      {52, 32, 0.88},             // raise_b_midlip_o
                      {4, 46, 0.62},              // lower_t_midlip
                      {51, 22, 0.8},              // lower_t_midlip_o
                      {19, 98, 0.6},              // close_t_l_eyelid
                      {20, 92, 0.58}};            // close_t_r_eyelid
  speech_loop(4, bars);
}

// The two halves of the loop apart (issue 20): does the renderer show the motion, and does
// the tracker read what the renderer shows? First the renderer's own landmark vertices
// encoded as the tracker encodes its landmarks: what a tracker with perfect landmarks reads.
TEST(ClosedLoopSpeech, RendererLandmarksEncodeBackAt4Hz) {
  if (!feri::data::find(feri::data::Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent (default face)";
  const fap::Stream s = speech_stream(4);
  const fap::Stream back = encode_renderer_landmarks(s);
  std::vector<Bar> bars;
  for (int k : {3, 6, 7, 53, 54, 5, 52, 4, 51}) bars.push_back({k, 10, 0.95, 0.99});
  expect_recovered(s, back, bars, "renderer landmarks 4 Hz");
}

// Then the tracker against those vertices: each moving lip landmark's motion from the
// neutral frame, in pixels, as `feri track --curves` reads it and as the renderer moved it,
// held to what is reached. The renderer moves the outer lips' middles (57, 51) alone for
// FAPs 52 and 51, a narrow dent in the lip's edge that dlib's shape model and the flow
// window average away: the points follow it by that edge against the skin
// (TrackOptions::lip_edges), as the inner lower lip (66) follows its edge over the teeth.
TEST(ClosedLoopSpeech, TrackerFollowsTheRenderersLipsAt4Hz) {
  if (std::string why; !closed_loop_available(why)) GTEST_SKIP() << why;
  const fs::path d = temp_dir() / "loop-speech-landmarks";
  const fap::Stream s = speech_stream(4);
  fap::Stream back;
  render_and_track(s, d, back, "--curves " + (d / "curves.json").string());
  if (HasFatalFailure()) return;
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(d / "curves.json"));
  const auto truth = renderer_landmarks(renderer_face(), s);
  ASSERT_EQ(j["frames"].size(), truth.size());
  struct Coord {
    int landmark;
    bool y;  // the vertical motion, else the horizontal
    double min_r, min_slope, max_rms;  // the bars; the RMS in pixels
    double zero_share = kZeroShare;    // as in Bar
  };
  // The shortfalls, held as regression guards: the lip corners' stretch (54 x) and the
  // upper inner lip's middle (62) read part of their motion, and the left corner's height
  // (54 y) steps off by a few pixels once and stays there.
  const Coord coords[] = {{8, true, 0.99, 0.92, 0.4},         {48, false, 0.92, 0.75, 3.0},
                          {54, false, 0.92, 0.65, 3.8, 0.7},  {48, true, 0.94, 0.9, 0.9},
                          {54, true, 0.5, 0.6, 4.5, 1.6},     {51, true, 0.98, 0.8, 0.5},
                          {56, true, 0.98, 0.88, 0.7},        {57, true, 0.98, 0.92, 0.8},
                          {58, true, 0.95, 0.85, 1.2},        {62, true, 0.8, 0.4, 1.9, 1.0},
                          {65, true, 0.96, 0.9, 1.3},         {66, true, 0.94, 0.88, 1.9},
                          {67, true, 0.96, 0.9, 1.3}};
  for (const Coord& c : coords) {
    std::vector<double> a, b;
    const nlohmann::json& first = j["frames"][0]["landmarks"][size_t(c.landmark)];
    for (size_t i = 0; i < truth.size(); ++i) {
      const nlohmann::json& p = j["frames"][i]["landmarks"][size_t(c.landmark)];
      const cv::Point2f t = truth[i][size_t(c.landmark)] - truth[0][size_t(c.landmark)];
      a.push_back(c.y ? t.y : t.x);
      b.push_back(double(p[c.y ? 1 : 0]) - double(first[c.y ? 1 : 0]));
    }
    const Recovery f = recovery(a, b);
    std::printf("landmark %d %s: r = %.3f, rms = %.2f px (zero tracker %.2f), slope %.2f\n", c.landmark, c.y ? "y" : "x", f.r,
                f.rms, f.rms_zero, f.slope);
    const std::string what = "landmark " + std::to_string(c.landmark) + (c.y ? " y" : " x");
    EXPECT_GE(f.r, c.min_r) << what;
    EXPECT_GE(f.slope, c.min_slope) << what;
    EXPECT_LE(f.slope, 1.25) << what;
    EXPECT_LE(f.rms, c.max_rms) << what;
    EXPECT_LT(c.max_rms, c.zero_share * f.rms_zero) << what << ": the RMS bar passes a tracker that reads nothing";
  }
  if (!HasFailure() && !std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}
