// The whole video's landmarks smoothed without lag (track_video's last step).
#pragma once

#include "feri/track/one_euro.h"
#include "feri/track/track.h"

namespace feri {

// A whole video's landmarks smoothed without lag: the tracker's causal one-euro output
// averaged with the same filter run backwards over the unsmoothed landmarks, per run of
// frames between detections (where the tracker restarts its filters). The causal filter
// alone lags a few frames on a lip or lid moving slowly, which the lip FAPs (the lip's
// motion less the jaw's, each lagging on its own rhythm) read as error.
void smooth_without_lag(Track& track, const OneEuroParams& params);

}  // namespace feri
