// Training from a performer video (what `feri train` runs) and the default model, trained
// on first use and cached.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "feri/wrinkle/trainer.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/landmarks.h"

namespace feri {

struct VideoTrainOptions {
  int64_t first = 0, end = 950;    // frames [first, end); end < 0: to the end of the video
  std::string fap_file;            // empty: track the video (feri/track/track.h)
  int64_t neutral = -1;            // reference frame; < 0: the tracker's choice (with a FAP file: its frame nearest zero)
  std::string source;              // the video's name recorded in the model; empty: the file's name
  TrainOptions train = [] {
    TrainOptions t;
    t.render_mesh = true;
    return t;
  }();
  // With train.render_mesh: the render carries the head rotation FAPs, as `feri eval`'s does
  // (false: the neutral pose, as `feri eval --neutral-pose`).
  bool pose = true;
  // progress(stage, done, total): stage "track", "extract", "svr".
  std::function<void(const char*, int64_t, int64_t)> progress;
};

struct VideoTrainResult {
  WrinkleModel model;
  double track_seconds = 0;     // tracking (0 with a FAP file)
  double train_seconds = 0;     // everything after tracking: fit, decode, extraction, PCA, SVR
};

// Throws std::runtime_error subclasses naming the file on bad input.
VideoTrainResult train_from_video(const std::string& video, const render::LandmarkDetector& detector,
                                  const VideoTrainOptions& options);

// The default model: franck.mp4 frames 0-949, trained on first use and cached in
// data::cache_dir() under a name that carries its alignment, its extraction revision and the
// tracker's (a model trained otherwise is never read back). note() receives progress messages.
std::shared_ptr<const WrinkleModel> default_wrinkle_model(const render::LandmarkDetector& detector,
                                                          const std::function<void(const std::string&)>& note = {});
std::filesystem::path default_wrinkle_model_path();

}  // namespace feri
