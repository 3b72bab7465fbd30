// The whole video's landmarks smoothed without lag (track_video's last step).
#pragma once

#include "feri/track/track.h"

namespace feri {

// A whole video's landmarks smoothed without lag: each landmark's unsmoothed positions
// through a second-order Butterworth low-pass at cutoff_hz, forwards and then backwards,
// per run of frames between detections (where the tracker restarts). Flat up to near the
// cutoff, so the jaw, the lips and the lids at the rate of speech (2-4 Hz) keep their size
// while the jitter above it is cut: a first-order filter's forward and backward average (a
// one-euro filter's too) falls off from a third of its cutoff, where speech moves.
void smooth_without_lag(Track& track, double cutoff_hz);

}  // namespace feri
