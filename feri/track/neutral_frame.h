// The choice of the neutral frame: the frame whose FAPs are zero and whose face gives the
// FAPU.
#pragma once

#include <cstdint>

#include "feri/track/track.h"

namespace feri {

// The rule for --neutral-frame auto: among the frames with a face (of the first
// `window_seconds` if it is positive; by default the whole video, because a performer does
// not always start neutral, and the first seconds' medians would then be a smile's) whose
// mouth opening is in the lowest quarter of theirs, the one minimising
//   mouth opening + |mouth width - median| + |brow height - median| + |eye opening - median|
//   + |yaw - median| + |pitch - median| + |roll - median|
// with lengths in inter-ocular distances of the frame itself (stabilised, so scale-free) and
// angles in radians. Throws TrackError when no frame has a face.
int64_t choose_neutral_frame(const Track& track, double window_seconds = 0);

}  // namespace feri
