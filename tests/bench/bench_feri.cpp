// Benchmarks of the wrinkle model (issue 6):
//  - BM_TrainAfterTracking: `feri train` on franck.mp4 frames 0-949, the time after tracking
//    (face fit on the neutral frame, decoding, FERI + ERI extraction, PCA, cross-validated
//    SVR). Goal: under 60 s. One iteration; the time is the manual time.
//  - BM_Render/geometry and BM_Render/wrinkles: deform + warp + composite of grace_hopper
//    (512x600) over a varied FAP sequence, without and with the wrinkle layer (the default
//    model, or $FERI_BENCH_MODEL). Goal: wrinkles cost under half the geometry-only frame time.
//    BM_Render/1 multiplies the wrinkles onto the finished frame (WrinkleLayer::apply),
//    BM_Render/2 the same on all cores, BM_Render/3 onto the photo before the warp
//    (apply_to_photo, what `feri render` does).
//  - BM_WrinkleApply: the layer alone on pre-rendered frames; BM_SvrPredict: its SVR part.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>

#include "feri/wrinkle/wrinkle_layer.h"
#include "feri/wrinkle/model_file.h"
#include "feri/wrinkle/train_video.h"
#include "feri/wrinkle/wrinkle_model.h"
#include "render/composite.h"
#include "render/data_paths.h"
#include "render/default_face.h"
#include "render/deform.h"
#include "render/image_io.h"

namespace {

using namespace feri;

const render::LandmarkDetector& detector() {
  static render::LandmarkDetector d;
  return d;
}

void BM_TrainAfterTracking(benchmark::State& state) {
  const auto video = data::find(data::Item::FranckVideo);
  if (!video) {
    state.SkipWithError("franck.mp4 not in the setup cache (scripts/setup)");
    return;
  }
  for (auto _ : state) {
    VideoTrainOptions o;
    const VideoTrainResult r = train_from_video(video->string(), detector(), o);
    state.SetIterationTime(r.train_seconds);
    state.counters["track_s"] = r.track_seconds;
    state.counters["components"] = r.model.components();
    state.counters["cv_rel"] = r.model.info.cv_relative;
    state.counters["pca_feri"] = r.model.info.pca_rmse_feri;
    state.counters["pca_eri"] = r.model.info.pca_rmse_eri;
  }
}
BENCHMARK(BM_TrainAfterTracking)->Iterations(1)->UseManualTime()->Unit(benchmark::kSecond);

struct RenderFixture {
  render::FaceModel face;
  cv::Mat photo;
  std::shared_ptr<const WrinkleModel> model;
  std::vector<fap::Frame> frames;
};

RenderFixture& fixture() {
  static std::optional<RenderFixture> f;
  if (!f) {
    f.emplace();
    f->face = render::default_face(detector);
    f->photo = render::read_image_bgr8(f->face.photo.path);
    const char* m = std::getenv("FERI_BENCH_MODEL");
    f->model = m ? std::make_shared<const WrinkleModel>(load_model(m)) : default_wrinkle_model(detector());
    for (int i = 0; i < 240; ++i) {
      fap::Frame g;
      for (int k = 1; k <= fap::kNumFaps; ++k) g.set(k, 0);
      const double t = i / 24.0;
      for (int k = 31; k <= 36; ++k) g.set(k, 150 * (0.5 + 0.5 * std::sin(1.3 * t)));
      for (int k : {12, 13, 59, 60}) g.set(k, 120 * (0.5 + 0.5 * std::sin(0.7 * t + 1)));
      for (int k : {53, 54}) g.set(k, 80 * (0.5 + 0.5 * std::sin(0.9 * t)));
      g.set(3, 200 * (0.5 + 0.5 * std::sin(2.1 * t)));
      f->frames.push_back(fap::expand_high_level(g));
    }
  }
  return *f;
}

// The render benchmarks need grace_hopper.jpg and dlib's model; without them: skipped.
bool have_face_data(benchmark::State& state) {
  if (data::find(data::Item::DefaultFace) && data::find(data::Item::DlibLandmarks)) return true;
  state.SkipWithError("grace_hopper.jpg or dlib's model not installed");
  return false;
}

void BM_Render(benchmark::State& state) {
  if (!have_face_data(state)) return;
  RenderFixture& f = fixture();
  render::Deformer deformer(f.face);
  render::Compositor comp(f.face, f.photo, 0);
  WrinkleOptions wo;
  wo.threads = state.range(0) == 2 || state.range(0) == 4 ? 0 : 1;
  if (state.range(0) >= 3)
    comp.add_source_layer(make_wrinkle_source_layer(f.model, f.face, wo));
  else if (state.range(0))
    comp.add_layer(make_wrinkle_layer(f.model, f.face, wo));
  std::vector<cv::Point2f> d;
  cv::Mat out;
  size_t i = 0;
  for (auto _ : state) {
    const fap::Frame& g = f.frames[i++ % f.frames.size()];
    deformer.deform(g, d);
    comp.render(d, g, out);
    benchmark::DoNotOptimize(out.data);
  }
  state.counters["fps"] = benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
  static const char* const kLabels[] = {"geometry", "wrinkles on the frame", "wrinkles on the frame, layer on all cores",
                                        "wrinkles on the photo (feri render)", "wrinkles on the photo, layer on all cores"};
  state.SetLabel(kLabels[state.range(0)]);
}
// Time is wall time (the frame time; the warp uses every core), CPU the whole process's CPU
// time per frame.
BENCHMARK(BM_Render)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Arg(4)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMicrosecond);

// The wrinkle layer alone on the same frames, already rendered (geometry excluded), with the
// SVR prediction alone beside it.
void BM_WrinkleApply(benchmark::State& state) {
  if (!have_face_data(state)) return;
  RenderFixture& f = fixture();
  render::Deformer deformer(f.face);
  render::Compositor comp(f.face, f.photo, 0);
  const size_t n = 48;
  std::vector<std::vector<cv::Point2f>> ds(n);
  std::vector<cv::Mat> frames(n);
  for (size_t i = 0; i < n; ++i) {
    deformer.deform(f.frames[i * 5], ds[i]);
    comp.render(ds[i], f.frames[i * 5], frames[i]);
  }
  WrinkleOptions wo;
  wo.threads = int(state.range(0));
  WrinkleLayer layer(f.model, f.face, wo);
  cv::Mat out;
  size_t i = 0;
  for (auto _ : state) {
    const size_t k = i++ % n;
    state.PauseTiming();
    frames[k].copyTo(out);
    state.ResumeTiming();
    layer.apply(out, ds[k], f.frames[k * 5]);
    benchmark::DoNotOptimize(out.data);
  }
  state.SetLabel(std::to_string(wo.threads) + (wo.threads == 1 ? " thread" : " threads"));
}
BENCHMARK(BM_WrinkleApply)->Arg(1)->Arg(2)->MeasureProcessCPUTime()->UseRealTime()->Unit(benchmark::kMicrosecond);

// apply_to_photo alone: the render path's per-frame wrinkle cost (the warp excluded), with
// the baseline loops (0) and the AVX2 ones where the CPU has them (1, the default).
void BM_WrinklePhoto(benchmark::State& state) {
  if (!have_face_data(state)) return;
  RenderFixture& f = fixture();
  WrinkleOptions wo;
  wo.avx2 = state.range(0) != 0;
  WrinkleLayer layer(f.model, f.face, wo);
  cv::Mat source = f.photo.clone();
  size_t i = 0;
  for (auto _ : state) {
    layer.apply_to_photo(f.photo, source, f.frames[i++ % f.frames.size()]);
    benchmark::DoNotOptimize(source.data);
  }
}
BENCHMARK(BM_WrinklePhoto)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_SvrPredict(benchmark::State& state) {
  if (!have_face_data(state)) return;
  RenderFixture& f = fixture();
  SvrPredictor p(f.model->svr);
  std::vector<float> c(size_t(f.model->components()));
  float x[kFapDims];
  size_t i = 0;
  for (auto _ : state) {
    f.model->norm.apply(fap_vector(f.frames[i++ % f.frames.size()]), x);
    p.predict(x, c.data());
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["support_vectors"] = double(f.model->svr.sv.rows());
}
BENCHMARK(BM_SvrPredict)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
