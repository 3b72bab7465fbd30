// A performer: a video of a real face with its FAPs per frame (tracked, or read from a FAP
// file), its neutral frame, and the reference face fitted on that frame. Training
// (train_video.h) and evaluation (evaluate.h) both start from one.
#pragma once

#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/track/track.h"
#include "render/face_model.h"
#include "render/landmarks.h"

namespace feri {

struct PerformerOptions {
  int64_t max_frames = -1;  // track only the first N frames (-1: all)
  std::string fap_file;     // the video's FAPs (from `feri track`); empty: track the video
  // The neutral frame; < 0: the tracker's choice (with a FAP file: its frame nearest zero).
  int64_t neutral = -1;
  // A neutral frame past the tracked frames falls back to the tracker's choice instead of
  // being refused (an evaluation on fewer frames than the model was trained on).
  bool neutral_fallback = false;
  double pose_tolerance = TrackOptions{}.pose_tolerance;  // TrackOptions::pose_tolerance
  std::function<void(int64_t done, int64_t total)> track_progress;
};

struct Performer {
  std::string video;
  std::optional<Track> track;     // when the video was tracked
  std::vector<fap::Frame> faps;   // by frame index from 0; lost frames have an empty mask
  std::optional<fap::Fapu> fapu;  // the tracked neutral frame's
  int64_t neutral = 0;
  double track_seconds = 0;       // 0 with a FAP file
  cv::Mat reference;              // the neutral frame (fit_reference)
  render::FaceModel face;         // fitted on it, with the tracked FAPU (fit_reference)
};

// Tracks and encodes the video (or reads its FAP file) and settles the neutral frame.
// Throws TrackError, fap errors or std::runtime_error naming the file.
Performer open_performer(const std::string& video, const render::LandmarkDetector& detector,
                         const PerformerOptions& options);
// Decodes the neutral frame and fits the reference face on it. Throws std::runtime_error
// naming the video when the frame cannot be decoded, render's errors when no face fits.
void fit_reference(Performer& performer, const render::LandmarkDetector& detector);

// The 68 landmarks' vertices of a face mesh at the given positions (deformed or rest): the
// render's own landmarks. Throws std::invalid_argument when the mesh lacks one.
std::vector<cv::Point2f> landmarks_of(const render::Mesh& mesh, const std::vector<cv::Point2f>& vertices);

}  // namespace feri
