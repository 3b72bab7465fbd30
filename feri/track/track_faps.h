// `feri track` as one library call: a video of a real face tracked (track_video), encoded
// as FAPs against its neutral frame (encode_track) and written as a FAP stream, with the
// curves JSON and the debug overlay (output.h) when they are asked for. The caller opens
// the outputs, so that it can refuse them before tracking starts and commit them after.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/track/encode.h"
#include "feri/track/track.h"

namespace feri {

struct TrackFapsOptions {
  TrackOptions track;
  int64_t neutral = -1;  // the neutral frame (0-based); -1: choose_neutral_frame
  std::string name;      // the FAP header's name; empty: the video's file name
  // The curves JSON (curves_json), written to curves_file; curves names it in messages.
  std::string curves;
  std::FILE* curves_file = nullptr;
  // The debug overlay (draw_overlay on every frame), at the video's rate and size; empty:
  // none. The video must then be a file, as it is read twice. overlay_fd >= 0: written into
  // that descriptor (render::VideoOptions::fd).
  std::string overlay;
  int overlay_fd = -1;
};

// Frames [first, end) of a video.
struct FrameRange {
  int64_t first = 0, end = 0;
};

struct TrackedFaps {
  Track track;
  Encoded encoded;
  std::vector<FrameRange> lost;  // the stretches without a face, in order (their FAPs are masked out)
};

// The stretches of a track's frames without a face.
std::vector<FrameRange> lost_ranges(const Track& track);
// "frames 40-69, 100" (inclusive, as users read them); past `most` stretches, "and N more".
std::string ranges_text(const std::vector<FrameRange>& ranges, size_t most = 8);

// Tracks the video and writes its FAP header and frames into faps (then flushed), the curves
// and the overlay. Throws TrackError (as track_video and encode_track do, and when the curves
// cannot be written) and render::VideoError for the overlay.
TrackedFaps track_faps(const std::string& video, const render::LandmarkDetector& detector, fap::Sink& faps,
                       const TrackFapsOptions& options);

}  // namespace feri
