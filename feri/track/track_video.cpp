#include "feri/track/track.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <memory>
#include <thread>

#include "feri/track/frame_queue.h"
#include "feri/track/smoothing.h"
#include "render/video.h"

namespace feri {

Track track_video(const std::string& path, const render::LandmarkDetector& detector, const TrackOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<render::VideoReader> reader;
  try {
    reader = std::make_unique<render::VideoReader>(path);
  } catch (const render::VideoError& e) {
    throw TrackError(e.what());
  }
  Track track;
  track.source = path;
  track.rate = reader->rate();
  track.size = reader->size();
  for (size_t i = 0; i < size_t(render::kNumLandmarks); ++i) track.windows.push_back(flow_window_of(i, options));
  if (track.rate.num <= 0 || track.rate.den <= 0) throw TrackError(path + ": the video has no frame rate");
  int64_t total = reader->frame_count();
  if (options.max_frames >= 0 && (total < 0 || total > options.max_frames)) total = options.max_frames;
  if (total > 0) track.frames.reserve(size_t(total));

  Tracker tracker(detector, track.rate, options);
  const int64_t limit = options.max_frames;
  const size_t batch = size_t(std::max(1, options.batch));
  auto run = [&](auto&& next_frame) {
    std::vector<cv::Mat> frames(batch);
    for (;;) {
      size_t n = 0;
      while (n < batch && (limit < 0 || int64_t(track.frames.size() + n) < limit) && next_frame(frames[n])) ++n;
      if (n == 0) break;
      std::vector<TrackedFrame> res = tracker.step(std::span<const cv::Mat>(frames.data(), n));
      for (size_t k = 0; k < n; ++k) {
        track.lost += !res[k].found;
        if (options.on_frame) options.on_frame(int64_t(track.frames.size()), frames[k], res[k]);
        track.frames.push_back(std::move(res[k]));
        if (options.progress) options.progress(int64_t(track.frames.size()), total);
      }
      if (n < batch) break;
    }
  };
  try {
    if (options.threaded_decode) {
      FrameQueue q(8);
      std::thread producer([&] {
        try {
          int64_t n = 0;
          cv::Mat m;
          while (limit < 0 || n < limit) {
            if (!reader->read(m)) break;
            ++n;
            if (!q.push(m.clone())) break;
          }
          q.finish();
        } catch (...) {
          q.finish(std::current_exception());
        }
      });
      try {
        run([&](cv::Mat& m) { return q.pop(m); });
      } catch (...) {
        q.stop();
        producer.join();
        throw;
      }
      q.stop();
      producer.join();
    } else {
      run([&](cv::Mat& m) { return reader->read(m); });
    }
  } catch (const render::VideoError& e) {
    throw TrackError(e.what());
  }
  if (track.frames.empty()) throw TrackError(path + ": the video has no frames");
  if (track.lost == int64_t(track.frames.size()))
    throw TrackError(path + ": no face found in any of the " + std::to_string(track.frames.size()) + " frames");
  if (options.smooth) smooth_without_lag(track, options.video_cutoff_hz);
  track.detections = tracker.detections();
  track.predictions = tracker.predictions();
  track.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return track;
}

}  // namespace feri
