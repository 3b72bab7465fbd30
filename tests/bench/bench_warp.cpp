// Warping and video encoding at 512x600 (the default face), in one run:
//  - the usual per-triangle approach (learnopencv FaceMorph / face_morpher: warpAffine of each
//    triangle's bounding box, then a polygon mask): the baseline to beat, over all triangles
//    and, for reference, over the moving triangles only;
//  - feri's warper on a face-like animation (vertices in the face ellipse move) and on a
//    full-frame deformation (every interior vertex moves);
//  - x264 encoding pre-rendered frames alone vs warp + encode, at the same preset;
//  - the fitted default face driven by a smile, by a smile with head motion, and by FAPs
//    tracked from franck.mp4 in the setup (`feri track`; skipped without the video).
// The synthetic scenes use a Delaunay mesh (tests/render/test_mesh.h) so that the warper is
// measured on its own; the fitted-face benchmarks use the face template.
// A summary with frames/s and ratios is printed at the end.
#include "fap/fap.h"
#include "render/data_paths.h"
#include "render/video.h"
#include "render/composite.h"
#include "render/default_face.h"
#include "render/deform.h"
#include "render/warp.h"
#include "tests/render/test_mesh.h"

#include <benchmark/benchmark.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <unistd.h>

namespace {

using feri::render::Tri;

constexpr int kFrames = 64;  // distinct deformation frames, cycled
constexpr int kTrackedFrames = 100;
const char* kPreset = "veryfast";
const char* const kPresets[] = {"veryfast", "medium"};  // the fitted-face pairs' presets, by argument

struct Scene {
  cv::Mat photo;
  feri::test::Mesh mesh;
  std::vector<std::vector<cv::Point2f>> face, full;  // per frame destination vertices
  Scene() {
    photo = cv::imread(feri::data::require(feri::data::Item::DefaultFace).string(), cv::IMREAD_COLOR);
    mesh = feri::test::delaunay_mesh(photo.size());
    for (int i = 0; i < kFrames; ++i) {
      face.push_back(feri::test::face_motion(mesh, photo.size(), 6.0f, 0.2f * float(i)));
      full.push_back(feri::test::jitter(mesh, photo.size(), 6.0f, unsigned(i + 1)));
    }
  }
};
const Scene& scene() {
  static Scene s;
  return s;
}

// The per-triangle baseline: bounding-box warpAffine + mask, as in learnopencv's FaceMorph
// (in 8 bit with an 8-bit mask and copyTo, which is faster than its float blending).
void baseline_warp(const cv::Mat& src, const std::vector<cv::Point2f>& sp, const std::vector<cv::Point2f>& dp,
                   const std::vector<Tri>& tris, bool moving_only, cv::Mat& out) {
  src.copyTo(out);
  cv::Mat warped, mask;
  for (const Tri& t : tris) {
    cv::Point2f s[3] = {sp[t[0]], sp[t[1]], sp[t[2]]}, d[3] = {dp[t[0]], dp[t[1]], dp[t[2]]};
    if (moving_only && s[0] == d[0] && s[1] == d[1] && s[2] == d[2]) continue;
    cv::Rect r1 = cv::boundingRect(std::vector<cv::Point2f>(s, s + 3));
    cv::Rect r2 = cv::boundingRect(std::vector<cv::Point2f>(d, d + 3));
    r1 &= cv::Rect(0, 0, src.cols, src.rows);
    r2 &= cv::Rect(0, 0, src.cols, src.rows);
    if (r1.empty() || r2.empty()) continue;
    cv::Point2f s1[3], d1[3];
    cv::Point di[3];
    for (int k = 0; k < 3; ++k) {
      s1[k] = s[k] - cv::Point2f(float(r1.x), float(r1.y));
      d1[k] = d[k] - cv::Point2f(float(r2.x), float(r2.y));
      di[k] = cv::Point(int(std::lround(d1[k].x)), int(std::lround(d1[k].y)));
    }
    cv::Mat M = cv::getAffineTransform(s1, d1);
    cv::warpAffine(src(r1), warped, M, r2.size(), cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
    mask.create(r2.size(), CV_8U);
    mask.setTo(0);
    cv::fillConvexPoly(mask, di, 3, cv::Scalar(255), cv::LINE_8);
    warped.copyTo(out(r2), mask);
  }
}

double process_cpu_seconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

void set_fps(benchmark::State& state, int64_t frames) {
  state.counters["fps"] = benchmark::Counter(double(frames), benchmark::Counter::kIsRate);
}

void BM_BaselinePerTriangle(benchmark::State& state) {
  const Scene& s = scene();
  cv::Mat out;
  int64_t i = 0;
  for (auto _ : state) {
    baseline_warp(s.photo, s.mesh.pts, s.face[i % kFrames], s.mesh.tris, state.range(0) != 0, out);
    benchmark::DoNotOptimize(out.data);
    ++i;
  }
  set_fps(state, i);
  state.counters["triangles"] = double(s.mesh.tris.size());
}
BENCHMARK(BM_BaselinePerTriangle)->ArgName("moving_only")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Warper(benchmark::State& state) {
  const Scene& s = scene();
  const auto& frames = state.range(0) ? s.full : s.face;
  feri::render::Warper w(int(state.range(1)));
  cv::Mat out;
  int64_t i = 0, pixels = 0;
  for (auto _ : state) {
    w.warp(s.photo, s.mesh.pts, frames[i % kFrames], s.mesh.tris, out);
    benchmark::DoNotOptimize(out.data);
    pixels += w.last_stats().pixels_warped;
    ++i;
  }
  set_fps(state, i);
  state.counters["moved_px_share"] = double(pixels) / double(i) / double(s.photo.total());
}
BENCHMARK(BM_Warper)
    ->ArgNames({"full_frame", "threads"})
    ->Args({0, 1})->Args({0, 2})->Args({1, 1})->Args({1, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

std::string temp_mp4() {
  return (std::filesystem::temp_directory_path() / ("feri-bench-" + std::to_string(getpid()) + ".mp4")).string();
}

constexpr int kEncodeFrames = 150;

// Encodes kEncodeFrames frames, produced by `frame(i)`, into an H.264 file per iteration.
void encode_frames(benchmark::State& state, cv::Size size, const std::function<const cv::Mat&(int)>& frame,
                   const char* preset = kPreset) {
  const std::string path = temp_mp4();
  int64_t n = 0;
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    feri::render::VideoOptions o;
    o.preset = preset;
    o.rate = {25, 1};
    auto v = feri::render::open_video(path, size, o);
    for (int i = 0; i < kEncodeFrames; ++i) v->write(frame(i));
    v->finish();
    n += kEncodeFrames;
  }
  std::filesystem::remove(path);
  set_fps(state, n);
  // Frames per second of CPU time over all threads: what the frames cost, whatever the load
  // on the machine (on an idle one, with every core busy, the two rates agree).
  state.counters["cpu_fps"] = double(n) / (process_cpu_seconds() - cpu0);
}

// x264 alone on frames rendered beforehand.
void BM_EncodeOnly(benchmark::State& state) {
  const Scene& s = scene();
  feri::render::Warper w;
  std::vector<cv::Mat> rendered(kFrames);
  for (int i = 0; i < kFrames; ++i) w.warp(s.photo, s.mesh.pts, s.face[i], s.mesh.tris, rendered[i]);
  encode_frames(state, s.photo.size(), [&](int i) -> const cv::Mat& { return rendered[i % kFrames]; });
}
BENCHMARK(BM_EncodeOnly)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// Warp each frame, then encode it: the render loop of `feri render`.
void BM_WarpAndEncode(benchmark::State& state) {
  const Scene& s = scene();
  feri::render::Warper w;
  cv::Mat frame;
  encode_frames(state, s.photo.size(), [&](int i) -> const cv::Mat& {
    w.warp(s.photo, s.mesh.pts, s.face[i % kFrames], s.mesh.tris, frame);
    return frame;
  });
}
BENCHMARK(BM_WarpAndEncode)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

// FAPs tracked from the first kTrackedFrames frames (4 s) of franck.mp4 by `feri track` (resolved as
// `feri render` resolves them), or none when the video is absent (scripts/setup fetches it).
std::vector<fap::Frame> tracked_franck() {
  const auto video = feri::data::find(feri::data::Item::FranckVideo);
  if (!video) return {};
  const std::string path = (std::filesystem::temp_directory_path() / ("feri-bench-franck-" + std::to_string(getpid()) + ".fap")).string();
  const std::string cmd = std::string(FERI_BIN) + " track '" + video->string() + "' --max-frames " +
                          std::to_string(kTrackedFrames) + " -o '" + path + "' > /dev/null 2>&1";
  std::vector<fap::Frame> frames;
  if (std::system(cmd.c_str()) == 0) {
    fap::Source src = fap::Source::open(path);
    fap::Resolver resolver;
    fap::Frame f;
    while (src.next(f)) frames.push_back(fap::expand_high_level(resolver.resolve(f)));
  }
  std::filesystem::remove(path);
  return frames;
}

// The real thing: the default face fitted with the template mesh (render::default_face),
// frames of a smile with the jaw opening, through Deformer + Compositor (eyes, mouth cavity).
// With head motion (as tracked and player-written streams have), FAPs 48-50 (pitch, yaw,
// roll) also move in every frame, so the whole head and the rings around it are warped.
// Motion kTracked: the FAPs tracked from franck.mp4, head motion and all.
enum Motion { kStill = 0, kHead = 1, kTracked = 2 };
struct FaceScene {
  feri::render::FaceModel model;
  cv::Mat photo;
  std::vector<cv::Point2f> rest;
  std::vector<Tri> tris;
  std::vector<fap::Frame> frames;
  std::vector<std::vector<cv::Point2f>> deformed;
  explicit FaceScene(int motion) {
    model = feri::render::default_face();
    photo = cv::imread(model.photo.path.string(), cv::IMREAD_COLOR);
    for (const auto& v : model.mesh.vertices) rest.push_back(v.p);
    for (const auto& t : model.mesh.triangles) tris.push_back(t.v);
    feri::render::Deformer def(model);
    const bool head_motion = motion == kHead;
    if (motion == kTracked) {
      frames = tracked_franck();
      for (const fap::Frame& f : frames) deformed.push_back(def.deform(f));
      return;
    }
    for (int i = 0; i < kFrames; ++i) {
      const double w = 0.5 - 0.5 * std::cos(2 * M_PI * i / kFrames);
      fap::Frame f;
      for (int n : {12, 13, 59, 60}) f.set(n, 220 * w);
      for (int n : {6, 7, 53, 54}) f.set(n, 120 * w);
      f.set(3, 400 * w);
      f.set(31, 150 * w), f.set(32, 150 * w);
      if (head_motion) {  // about +-6, +-9 and +-4 degrees (1e-5 rad units)
        const double a = 2 * M_PI * i / kFrames;
        f.set(48, 10000 * std::sin(a)), f.set(49, 16000 * std::sin(2 * a + 1)), f.set(50, 7000 * std::cos(a));
      }
      frames.push_back(f);
      deformed.push_back(def.deform(f));
    }
  }
};
const FaceScene& face_scene(int motion = kStill) {
  static FaceScene still(kStill), moving(kHead);
  if (motion != kTracked) return motion == kHead ? moving : still;
  static FaceScene tracked(kTracked);
  return tracked;
}
// Skips the tracked cases without franck.mp4; true when the scene has frames.
bool have_frames(benchmark::State& state, const FaceScene& s) {
  if (!s.frames.empty()) return true;
  state.SkipWithError("franck.mp4 is absent or could not be tracked (scripts/setup fetches it)");
  return false;
}

void BM_FaceBaselinePerTriangle(benchmark::State& state) {
  const FaceScene& s = face_scene();
  cv::Mat out;
  int64_t n = 0;
  for (auto _ : state) {
    baseline_warp(s.photo, s.rest, s.deformed[size_t(n % kFrames)], s.tris, false, out);
    ++n;
  }
  set_fps(state, n);
}
BENCHMARK(BM_FaceBaselinePerTriangle)->Unit(benchmark::kMillisecond)->UseRealTime();

// Deformation (FAPs to vertices, thin-plate spline) + warp + eyes + mouth, per frame.
void BM_FaceDeformComposite(benchmark::State& state) {
  const FaceScene& s = face_scene(int(state.range(1)));
  if (!have_frames(state, s)) return;
  feri::render::Deformer def(s.model);
  feri::render::Compositor comp(s.model, s.photo, int(state.range(0)));
  std::vector<cv::Point2f> pts;
  cv::Mat out;
  int64_t n = 0;
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    const fap::Frame& f = s.frames[size_t(n) % s.frames.size()];
    def.deform(f, pts);
    comp.render(pts, f, out);
    ++n;
  }
  set_fps(state, n);
  state.counters["cpu_fps"] = double(n) / (process_cpu_seconds() - cpu0);  // all threads' CPU time
}
BENCHMARK(BM_FaceDeformComposite)
    ->ArgNames({"threads", "head"})
    ->Args({1, 0})->Args({2, 0})->Args({1, 1})->Args({2, 1})->Args({1, 2})->Args({2, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// x264 alone on the same fitted-face frames, rendered beforehand: the fair baseline for
// BM_FaceRenderAndEncode (the encoder's speed depends on the content).
void BM_FaceEncodeOnly(benchmark::State& state) {
  const FaceScene& s = face_scene(int(state.range(0)));
  if (!have_frames(state, s)) return;
  feri::render::Deformer def(s.model);
  feri::render::Compositor comp(s.model, s.photo);
  std::vector<cv::Mat> rendered(s.frames.size());
  std::vector<cv::Point2f> pts;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    def.deform(s.frames[size_t(i)], pts);
    comp.render(pts, s.frames[size_t(i)], rendered[size_t(i)]);
    rendered[size_t(i)] = rendered[size_t(i)].clone();
  }
  encode_frames(state, s.photo.size(), [&](int i) -> const cv::Mat& { return rendered[size_t(i) % rendered.size()]; },
                kPresets[state.range(1)]);
}

// The render loop of `feri render` on the fitted face, into H.264 at the same preset as BM_EncodeOnly.
void BM_FaceRenderAndEncode(benchmark::State& state) {
  const FaceScene& s = face_scene(int(state.range(0)));
  if (!have_frames(state, s)) return;
  feri::render::Deformer def(s.model);
  feri::render::Compositor comp(s.model, s.photo);
  std::vector<cv::Point2f> pts;
  cv::Mat frame;
  encode_frames(state, s.photo.size(), [&](int i) -> const cv::Mat& {
    const fap::Frame& f = s.frames[size_t(i) % s.frames.size()];
    def.deform(f, pts);
    comp.render(pts, f, frame);
    return frame;
  }, kPresets[state.range(1)]);
}

// Each pair in turn (encode alone, then render + encode), so that both of a pair see the
// same load on the machine: still face and head motion, at veryfast and at medium.
#define FACE_ENCODE_PAIR(head, preset)                                                                            \
  BENCHMARK(BM_FaceEncodeOnly)->ArgNames({"head", "preset"})->Args({head, preset})->Unit(benchmark::kMillisecond) \
      ->UseRealTime()->Iterations(3);                                                                             \
  BENCHMARK(BM_FaceRenderAndEncode)->ArgNames({"head", "preset"})->Args({head, preset})                           \
      ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3)
FACE_ENCODE_PAIR(0, 0);
FACE_ENCODE_PAIR(1, 0);
FACE_ENCODE_PAIR(1, 1);
FACE_ENCODE_PAIR(2, 0);
FACE_ENCODE_PAIR(2, 1);

// Console output as usual, plus the fps of every run kept for the summary.
class Reporter : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> fps, cpu_fps;
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const auto& r : runs) {
      // One figure per benchmark: the run itself, or the median of --benchmark_repetitions.
      if (r.run_type != Run::RT_Iteration && r.aggregate_name != "median") continue;
      if (auto it = r.counters.find("fps"); it != r.counters.end()) fps[r.run_name.str()] = it->second.value;
      if (auto it = r.counters.find("cpu_fps"); it != r.counters.end()) cpu_fps[r.run_name.str()] = it->second.value;
    }
  }
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  Reporter rep;
  benchmark::RunSpecifiedBenchmarks(&rep);
  auto get = [&](const std::string& prefix, const std::map<std::string, double>* from = nullptr) {
    for (const auto& [name, v] : from ? *from : rep.fps)
      if (name.rfind(prefix, 0) == 0) return v;
    return 0.0;
  };
  const double base = get("BM_BaselinePerTriangle/moving_only:0"), base_moving = get("BM_BaselinePerTriangle/moving_only:1");
  const double face = get("BM_Warper/full_frame:0/threads:2"), face1 = get("BM_Warper/full_frame:0/threads:1");
  const double full = get("BM_Warper/full_frame:1/threads:2");
  const double enc = get("BM_EncodeOnly"), e2e = get("BM_WarpAndEncode");
  std::printf("\nsummary (512x600, %zu triangles, frames/s):\n", scene().mesh.tris.size());
  if (base > 0) {
    std::printf("  baseline per-triangle warpAffine+mask: %8.0f (moving triangles only: %.0f)\n", base, base_moving);
    std::printf("  feri warper, face motion, 2 threads:   %8.0f  = %.1fx baseline (%.1fx the moving-only baseline)\n",
                face, face / base, base_moving > 0 ? face / base_moving : 0.0);
    std::printf("  feri warper, face motion, 1 thread:    %8.0f  = %.1fx baseline\n", face1, face1 / base);
    std::printf("  feri warper, full-frame, 2 threads:    %8.0f  = %.1fx baseline\n", full, full / base);
  }
  if (enc > 0)
    std::printf("  x264 (%s) encode only: %.0f, warp + encode: %.0f = %.0f%% of encode only\n", kPreset, enc, e2e,
                100 * e2e / enc);
  const double fbase = get("BM_FaceBaselinePerTriangle");
  if (fbase > 0) {
    std::printf("fitted default face (%zu triangles):\n", face_scene().tris.size());
    std::printf("  baseline per-triangle warpAffine+mask: %8.0f\n", fbase);
  }
  const char* const motions[] = {"still head ", "head moving", "tracked    "};
  for (int head : {0, 1, 2}) {
    const std::string h = "/head:" + std::to_string(head);
    const double comp2 = get("BM_FaceDeformComposite/threads:2" + h), comp1 = get("BM_FaceDeformComposite/threads:1" + h);
    const double cpu1 = get("BM_FaceDeformComposite/threads:1" + h, &rep.cpu_fps);
    if (comp2 > 0)
      std::printf("  deform + composite, %s: %6.0f with 2 threads, %6.0f with 1 (per CPU second: %.0f)\n",
                  motions[head], comp2, comp1, cpu1);
  }
  for (int head : {0, 1, 2})
    for (int preset : {0, 1}) {
      const std::string a = "/head:" + std::to_string(head) + "/preset:" + std::to_string(preset);
      const double alone = get("BM_FaceEncodeOnly" + a), all = get("BM_FaceRenderAndEncode" + a);
      const double cpu_alone = get("BM_FaceEncodeOnly" + a, &rep.cpu_fps), cpu_all = get("BM_FaceRenderAndEncode" + a, &rep.cpu_fps);
      if (alone > 0 && all > 0)
        std::printf("  %s, x264 %-8s alone %5.0f, deform + composite + x264 %5.0f = %3.0f%% of x264 alone "
                    "(per CPU second: %.0f, %.0f = %.0f%%)\n",
                    motions[head], kPresets[preset], alone, all, 100 * all / alone, cpu_alone,
                    cpu_all, 100 * cpu_all / cpu_alone);
    }
  benchmark::Shutdown();
  return 0;
}
