// Tracking throughput on franck.mp4 (360x288, 24 fps), decoding included: frames/s of
// feri::track_video on the first 1200 frames (50 s of video), against decoding alone.
// The design's goal is 150 frames/s on the project's 2-core machines.
// Run: build/tests/bench/bench_track [--benchmark_filter=...]; FERI_BENCH_FRAMES overrides 1200.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "feri/track/encode.h"
#include "feri/track/inner_lips.h"
#include "feri/track/track.h"
#include "render/data_paths.h"
#include "render/landmarks.h"
#include "render/video.h"

namespace {

int64_t frames_to_use() {
  const char* e = std::getenv("FERI_BENCH_FRAMES");
  return e && *e ? std::atoll(e) : 1200;
}

const feri::render::LandmarkDetector* detector() {
  static const feri::render::LandmarkDetector* d = [] { return new feri::render::LandmarkDetector(); }();
  return d;
}

bool have_data(benchmark::State& state) {
  if (!feri::data::find(feri::data::Item::FranckVideo) || !feri::data::find(feri::data::Item::DlibLandmarks)) {
    state.SkipWithError("franck.mp4 or dlib's model is absent (run scripts/setup)");
    return false;
  }
  return true;
}

void BM_DecodeOnly(benchmark::State& state) {
  if (!have_data(state)) return;
  const std::string path = feri::data::find(feri::data::Item::FranckVideo)->string();
  const int64_t limit = frames_to_use();
  int64_t frames = 0;
  for (auto _ : state) {
    feri::render::VideoReader r(path);
    cv::Mat m;
    int64_t n = 0;
    while (n < limit && r.read(m)) ++n;
    frames += n;
  }
  state.counters["fps"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DecodeOnly)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

// franck.mp4's first frame and the detector's box of its face; false (the benchmark skipped
// with the reason) when the data or the face is absent.
bool first_frame_face(benchmark::State& state, cv::Mat& bgr, cv::Rect& box) {
  if (!have_data(state)) return false;
  feri::render::VideoReader r(feri::data::find(feri::data::Item::FranckVideo)->string());
  r.read(bgr);
  const auto faces = detector()->detect(bgr);
  if (faces.empty()) {
    state.SkipWithError("no face in franck.mp4's first frame");
    return false;
  }
  box = faces[0].box;
  return true;
}

// dlib's 68-landmark shape predictor alone on one franck frame (the tracker's main cost).
void BM_ShapePredictor(benchmark::State& state) {
  cv::Mat bgr;
  cv::Rect box;
  if (!first_frame_face(state, bgr, box)) return;
  for (auto _ : state) benchmark::DoNotOptimize(detector()->landmarks(bgr, box));
}
BENCHMARK(BM_ShapePredictor)->Unit(benchmark::kMicrosecond);

// The inner lips' colour edges on the same frame (per shape prediction; compare with the above).
void BM_RefineInnerLips(benchmark::State& state) {
  cv::Mat bgr;
  cv::Rect box;
  if (!first_frame_face(state, bgr, box)) return;
  const std::vector<cv::Point2f> lm = detector()->landmarks(bgr, box);
  for (auto _ : state) {
    std::vector<cv::Point2f> l = lm;
    feri::refine_inner_lips(bgr, l);
    benchmark::DoNotOptimize(l.data());
  }
}
BENCHMARK(BM_RefineInnerLips)->Unit(benchmark::kMicrosecond);

// Arguments: landmark interval (shape predictor every N frames), threaded decoding (0/1),
// batch (frames whose shape predictions run in parallel), the inner lips' colour edges (0/1).
void BM_Track(benchmark::State& state) {
  if (!have_data(state)) return;
  const std::string path = feri::data::find(feri::data::Item::FranckVideo)->string();
  feri::TrackOptions o;
  o.max_frames = frames_to_use();
  o.landmark_interval = int(state.range(0));
  o.threaded_decode = state.range(1) != 0;
  o.batch = int(state.range(2));
  o.refine_lips = state.range(3) != 0;
  const auto* det = detector();
  int64_t frames = 0, lost = 0, predictions = 0, detections = 0;
  for (auto _ : state) {
    feri::Track t = feri::track_video(path, *det, o);
    frames += int64_t(t.frames.size());
    lost += t.lost, predictions += t.predictions, detections += t.detections;
  }
  state.counters["fps"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
  state.counters["lost"] = double(lost) / double(state.iterations());
  state.counters["detections"] = double(detections) / double(state.iterations());
  state.counters["predictions"] = double(predictions) / double(state.iterations());
}
BENCHMARK(BM_Track)
    ->ArgNames({"interval", "decode_thread", "batch", "lip_edges"})
    ->Args({1, 1, 2, 1})
    ->Args({1, 1, 1, 1})
    ->Args({1, 1, 1, 0})
    ->Args({1, 0, 1, 1})
    ->Args({2, 1, 1, 1})
    ->Args({3, 1, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

// The encoding step alone (tracking done once): stabilisation, feature points, FAPs.
void BM_Encode(benchmark::State& state) {
  if (!have_data(state)) return;
  feri::TrackOptions o;
  o.max_frames = 240;
  static const feri::Track t =
      feri::track_video(feri::data::find(feri::data::Item::FranckVideo)->string(), *detector(), o);
  int64_t frames = 0;
  for (auto _ : state) {
    feri::Encoded e = feri::encode_track(t);
    benchmark::DoNotOptimize(e.frames.data());
    frames += int64_t(e.frames.size());
  }
  state.counters["fps"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Encode)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
