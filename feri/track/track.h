// Tracking a video of a real face and encoding it as FAPs: the tracker (tracker.h) over a
// whole video, decoded on a second thread, its landmarks smoothed without lag
// (smoothing.h); then encode.h turns the track into FAPs against a neutral frame
// (neutral_frame.h) and output.h writes the curves JSON and the debug overlay.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/track/tracker.h"
#include "render/landmarks.h"

namespace feri {

// The revision of what the tracker outputs, raised whenever a change moves its FAPs, so that
// what is trained on tracked FAPs and cached (the default wrinkle model) is trained again.
constexpr int kTrackerRevision = 4;

// A video that cannot be tracked: no frames, no face, unreadable. The message names the file.
struct TrackError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Track {
  std::string source;
  fap::Rational rate{25, 1};
  cv::Size size;
  std::vector<TrackedFrame> frames;
  // Per landmark, the side in pixels of the image window its flow follows (flow_window_of);
  // empty when the landmarks are points (a mesh's own vertices).
  std::vector<int> windows;
  int64_t lost = 0;         // frames without a face
  int64_t detections = 0;   // full-frame detector runs
  int64_t predictions = 0;  // shape predictor runs
  double seconds = 0;       // wall time of decoding and tracking
};

// Decodes and tracks a whole video. Throws TrackError for an unreadable file, a file without
// a video stream (audio only), zero frames, or no face in any frame.
Track track_video(const std::string& path, const render::LandmarkDetector& detector, const TrackOptions& options = {});

}  // namespace feri
