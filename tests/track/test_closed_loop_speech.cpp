// The closed loop at the rate of speech: the jaw, the lips and the upper lids at 2 and 4 Hz
// (syllables come at 3-6 a second), rendered with `feri render` and tracked back with
// `feri track`. The loops of test_closed_loop.cpp move at 0.25-0.8 Hz, where a tracker that
// smooths too much still reads r near 1; here the slope and the RMS error tell whether the
// motion comes back at its size. Skips with a message when dlib's model is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>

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
//  - The lower lip's middle (5, 52), whose flow drifts as the lip deforms fast under its
//    window and which dlib follows only in part; at 4 Hz the outer one reads worse than
//    zeros would.
//  - The upper lids (19, 20), whose flow windows are half lid and half eye opening, whose
//    eyeball stays while the lid moves: they fall short at slow rates too (the picture, not
//    speed; TrackerOnRenderer.LidsAndBrowsFollowTheMesh).
//  - The upper lip's middle (4, 51) and, at 4 Hz, the corners read only part of their motion.
TEST(ClosedLoopSpeech, At2Hz) {
  const Bar bars[] = {{3, 25, 0.85},              // open_jaw
                      {6, 30, 0.75},              // stretch_l_cornerlip
                      {7, 35, 0.75},              // stretch_r_cornerlip
                      {53, 35, 0.75},             // stretch_l_cornerlip_o
                      {54, 25, 0.75},             // stretch_r_cornerlip_o
                      {5, 80, 0.5, 0.8, 0.8},     // raise_b_midlip (shortfall)
                      {52, 100, 0.45, 0.7, 1.0},  // raise_b_midlip_o (shortfall)
                      {4, 48, 0.5},               // lower_t_midlip
                      {51, 35, 0.6},              // lower_t_midlip_o
                      {19, 85, 0.55},             // close_t_l_eyelid
                      {20, 115, 0.4, 0.9, 0.7}};  // close_t_r_eyelid (shortfall)
  speech_loop(2, bars);
}

TEST(ClosedLoopSpeech, At4Hz) {
  const Bar bars[] = {{3, 40, 0.78},              // open_jaw
                      {6, 45, 0.6},               // stretch_l_cornerlip
                      {7, 60, 0.5, 0.8, 0.8},     // stretch_r_cornerlip (shortfall)
                      {53, 55, 0.6, 0.9, 0.7},    // stretch_l_cornerlip_o (shortfall)
                      {54, 48, 0.7},              // stretch_r_cornerlip_o
                      {5, 90, 0.5, 0.6, 0.9},     // raise_b_midlip (shortfall)
                      {52, 190, 0.2, 0.15, 2.0},  // raise_b_midlip_o (shortfall: worse than zeros)
                      {4, 48, 0.45},              // lower_t_midlip
                      {51, 40, 0.55},             // lower_t_midlip_o
                      {19, 125, 0.4, 0.9, 0.8},   // close_t_l_eyelid (shortfall)
                      {20, 130, 0.35, 0.9, 0.8}}; // close_t_r_eyelid (shortfall)
  speech_loop(4, bars);
}
