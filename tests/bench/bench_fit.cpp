// Fitting a photo (issue 3): the fit once dlib's model is loaded (detection included;
// goal < 0.15 s for 512x600), its stages, and the whole `feri fit` command (goal < 1.5 s).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

#include "render/data_paths.h"
#include "render/fit.h"
#include "render/image_io.h"

using namespace feri::render;

namespace {

const LandmarkDetector& detector() {
  static const LandmarkDetector d;
  return d;
}
const cv::Mat& grace() {
  static const cv::Mat m = read_image_bgr8(feri::data::require(feri::data::Item::DefaultFace));
  return m;
}

void BM_FitGrace(benchmark::State& s) {
  Photo p;
  p.path = "grace_hopper.jpg";
  detector(), grace();  // load the models and the photo outside the timing
  for (auto _ : s) benchmark::DoNotOptimize(fit_face(grace(), p, detector()));
}
BENCHMARK(BM_FitGrace)->Unit(benchmark::kMillisecond)->UseRealTime();

// The baseline: dlib's landmarks for HOG's box alone, not averaged over boxes set by the
// landmarks (FitOptions::stable_landmarks); faster, but the fit jumps with the box.
void BM_FitGraceHogBoxLandmarks(benchmark::State& s) {
  Photo p;
  p.path = "grace_hopper.jpg";
  FitOptions o;
  o.stable_landmarks = false;
  detector(), grace();
  for (auto _ : s) benchmark::DoNotOptimize(fit_face(grace(), p, detector(), o));
}
BENCHMARK(BM_FitGraceHogBoxLandmarks)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Detect(benchmark::State& s) {
  detector(), grace();
  for (auto _ : s) benchmark::DoNotOptimize(detector().detect(grace()));
}
BENCHMARK(BM_Detect)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Landmarks(benchmark::State& s) {
  const cv::Rect box = detector().detect(grace()).at(0).box;
  for (auto _ : s) benchmark::DoNotOptimize(detector().landmarks(grace(), box));
}
BENCHMARK(BM_Landmarks)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_StableLandmarks(benchmark::State& s) {
  const cv::Rect box = detector().detect(grace()).at(0).box;
  for (auto _ : s) benchmark::DoNotOptimize(detector().stable_landmarks(grace(), box));
}
BENCHMARK(BM_StableLandmarks)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ReadPhoto(benchmark::State& s) {
  const auto path = feri::data::require(feri::data::Item::DefaultFace);
  for (auto _ : s) benchmark::DoNotOptimize(read_image_bgr8(path));
}
BENCHMARK(BM_ReadPhoto)->Unit(benchmark::kMillisecond)->UseRealTime();

// The whole command, model loading and process start included.
void BM_FitCommand(benchmark::State& s) {
  const std::string cmd = std::string(FERI_BIN) + " fit -q '" +
                          feri::data::require(feri::data::Item::DefaultFace).string() + "' -o /tmp/feri-bench-fit.json";
  for (auto _ : s)
    if (std::system(cmd.c_str()) != 0) s.SkipWithError("feri fit failed");
}
BENCHMARK(BM_FitCommand)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);

}  // namespace

BENCHMARK_MAIN();
