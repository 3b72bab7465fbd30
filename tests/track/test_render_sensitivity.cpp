// The tracker's sensitivity to a tiny change of the render: one FAP stream rendered on the
// default face in process, written twice with a change no one would see (another x264 crf,
// or the picture 1% brighter), each video tracked as `feri track --neutral-frame 0` tracks a
// render, and the two trackings compared stage by stage (the flow, dlib, their fusion, the
// smoothing, the pose and the encoder), each also against the renderer's own vertices (the
// truth). A tracker whose lip FAPs swing with such a change makes every round-trip figure
// partly a lottery. FERI_SENS_FAP names another FAP file; FERI_SENS_VERBOSE prints the
// landmarks' divergence frame by frame (FERI_SENS_LM: which landmark). Guards r between the
// two trackings per FAP on xface's joy. Skips without dlib's model or ../shared.
#include <gtest/gtest.h>

#include <algorithm>
#include <bitset>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "feri/track/encode.h"
#include "feri/track/head_pose.h"
#include "feri/track/inner_lips.h"
#include "feri/track/track.h"
#include "render/animation.h"
#include "render/data_paths.h"
#include "render/deform.h"
#include "render/video.h"
#include "tests/track/track_test_util.h"

namespace fs = std::filesystem;
using namespace track_test;

namespace {

// The renders and the renderer's landmark vertices of every frame of `s` (resolved as `feri
// render` resolves it).
struct Rendered {
  std::vector<cv::Mat> pictures;
  std::vector<std::vector<cv::Point2f>> truth;
};
Rendered render_stream(const fap::Stream& s) {
  const RendererFace rf = renderer_face();
  const feri::render::Deformer dfm(rf.face);
  feri::render::AnimationOptions ao;
  ao.warn = [](const std::string&) {};
  feri::render::Animation animation({rf.face}, ao);
  fap::Resolver resolver(fap::Policy::Hold);
  Rendered r;
  for (const fap::Frame& f : s.frames) {
    const fap::Frame e = fap::expand_high_level(resolver.resolve(f));
    r.pictures.push_back(animation.render(e).clone());
    const auto v = dfm.deform(e);
    std::vector<cv::Point2f>& lm = r.truth.emplace_back();
    for (int i : rf.vertex) lm.push_back(v[size_t(i)]);
  }
  return r;
}

// One tracking of the render: the pictures changed by `change`, written at `crf`, tracked.
struct Tracking {
  feri::Track track;
  feri::Encoded encoded;
  std::vector<std::vector<cv::Point2f>> stabilised;  // NeutralPose::stabilise, before the lips' bodies
};
Tracking track_render(const Rendered& r, const fs::path& video, int crf, const std::function<void(cv::Mat&)>& change,
                      const feri::render::LandmarkDetector& det) {
  feri::render::VideoOptions vo;
  vo.crf = crf;
  {
    auto w = feri::render::open_video(video.string(), r.pictures[0].size(), vo);
    for (const cv::Mat& m : r.pictures) {
      cv::Mat p = m.clone();
      if (change) change(p);
      w->write(p);
    }
    w->finish();
  }
  feri::TrackOptions o;
  o.pose_tolerance = feri::kRenderPoseTolerance;
  o.keep_stages = true;
  Tracking t;
  t.track = feri::track_video(video.string(), det, o);
  t.encoded = feri::encode_track(t.track, 0);
  const feri::NeutralPose pose(t.track.frames[0].landmarks, t.track.windows);
  for (const feri::TrackedFrame& f : t.track.frames) t.stabilised.push_back(pose.stabilise(f.landmarks, pose.fit(f.landmarks)));
  return t;
}

// A stage's landmarks in frame i of a tracking (empty: the stage did not run there).
using Stage = std::function<const std::vector<cv::Point2f>&(const Tracking&, size_t)>;
struct NamedStage {
  const char* name;
  Stage get;
};
const NamedStage kStages[] = {
    {"flow", [](const Tracking& t, size_t i) -> const auto& { return t.track.frames[i].flow; }},
    {"dlib", [](const Tracking& t, size_t i) -> const auto& { return t.track.frames[i].dlib; }},
    {"fused", [](const Tracking& t, size_t i) -> const auto& { return t.track.frames[i].unsmoothed; }},
    {"smoothed", [](const Tracking& t, size_t i) -> const auto& { return t.track.frames[i].landmarks; }},
    {"stabilised", [](const Tracking& t, size_t i) -> const auto& { return t.stabilised[i]; }},
};

// Per stage and lip landmark: the largest distance between the two trackings over the frames
// and the frame it is reached on, and each tracking's RMS error of the displacement from
// frame 0 against the truth's (IOD units).
void print_stages(const Tracking& a, const Tracking& b, const Rendered& r, bool verbose) {
  const double iod = feri::inter_ocular(r.truth[0]);
  const size_t n = r.truth.size();
  for (const NamedStage& st : kStages) {
    std::printf("stage %-10s lm: max|A-B| @frame  rmsA rmsB (IOD, displacement vs the truth)\n", st.name);
    static const size_t first = std::getenv("FERI_SENS_FROM") ? size_t(std::atoi(std::getenv("FERI_SENS_FROM"))) : 48;
    // Frame 0's landmarks of the stage, or the fused ones where it did not run there.
    const auto& a0 = st.get(a, 0).empty() ? a.track.frames[0].unsmoothed : st.get(a, 0);
    const auto& b0 = st.get(b, 0).empty() ? b.track.frames[0].unsmoothed : st.get(b, 0);
    for (size_t l = first; l < 68; ++l) {
      double worst = 0, ea = 0, eb = 0;
      size_t at = 0, m = 0;
      for (size_t i = 1; i < n; ++i) {
        const auto &pa = st.get(a, i), &pb = st.get(b, i);
        if (pa.empty() || pb.empty()) continue;
        const double d = cv::norm(pa[l] - pb[l]) / iod;
        if (d > worst) worst = d, at = i;
        const cv::Point2f dt = r.truth[i][l] - r.truth[0][l];
        ea += std::pow(cv::norm(pa[l] - a0[l] - dt) / iod, 2), eb += std::pow(cv::norm(pb[l] - b0[l] - dt) / iod, 2);
        ++m;
      }
      if (m == 0) continue;
      std::printf("  %-10s %2zu: %.4f @%3zu  %.4f %.4f\n", st.name, l, worst, at, std::sqrt(ea / double(m)),
                  std::sqrt(eb / double(m)));
    }
  }
  if (!verbose) return;
  // Frame by frame, for each landmark of FERI_SENS_LM (default 60): each stage's error
  // against the truth's displacement in A and in B (x, y; IOD units).
  const char* which = std::getenv("FERI_SENS_LM");
  const size_t l = which ? size_t(std::atoi(which)) : 60;
  std::printf("landmark %zu: per frame, A then B: error of flow / dlib / fused / smoothed against the truth (IOD)\n", l);
  for (size_t i = 1; i < n; ++i) {
    std::printf("%3zu truth %+.3f,%+.3f", i, (r.truth[i][l].x - r.truth[0][l].x) / iod, (r.truth[i][l].y - r.truth[0][l].y) / iod);
    for (const Tracking* t : {&a, &b}) {
      std::printf(" |");
      for (size_t k = 0; k < 4; ++k) {
        const auto& p = kStages[k].get(*t, i);
        if (p.empty()) {
          std::printf("       -      ");
          continue;
        }
        const cv::Point2f e = p[l] - t->track.frames[0].unsmoothed[l] - (r.truth[i][l] - r.truth[0][l]);
        std::printf(" %+.3f,%+.3f", e.x / iod, e.y / iod);
      }
    }
    std::printf("\n");
  }
}

// Per FAP that moves (the head pose's too): r of each tracking against the stream's own
// values and of the two trackings against each other, and the largest difference between
// them. Returns r between the two trackings per FAP.
std::map<int, double> print_faps(const fap::Stream& s, const Tracking& a, const Tracking& b) {
  std::map<int, double> out;
  fap::Resolver resolver(fap::Policy::Hold);
  std::vector<fap::Frame> in;
  for (const fap::Frame& f : s.frames) in.push_back(resolver.resolve(f));
  const std::bitset<fap::kNumFaps> obs = feri::observable_faps();
  for (int k = 3; k <= 60; ++k) {
    if (!obs.test(size_t(k - 1))) continue;
    std::vector<double> x, ya, yb;
    double diff = 0;
    for (size_t i = 0; i < in.size(); ++i) {
      x.push_back(in[i].value(k));
      ya.push_back(a.encoded.frames[i].value(k)), yb.push_back(b.encoded.frames[i].value(k));
      diff = std::max(diff, std::abs(ya.back() - yb.back()));
    }
    const double m = std::accumulate(x.begin(), x.end(), 0.0) / double(x.size());
    double v = 0;
    for (double e : x) v += (e - m) * (e - m);
    if (std::sqrt(v / double(x.size())) < 20) continue;
    out[k] = correlation(ya, yb);
    std::printf("FAP %2d %-22s r A %.3f  r B %.3f  r(A,B) %.3f  max|A-B| %.0f units\n", k, fap::fap_info(k).name,
                correlation(x, ya), correlation(x, yb), out[k], diff);
  }
  return out;
}

}  // namespace

TEST(RenderSensitivity, LipFapsHoldUnderAnInvisibleChange) {
  if (!feri::data::find(feri::data::Item::DlibLandmarks)) GTEST_SKIP() << "dlib's shape predictor is absent";
  const char* env = std::getenv("FERI_SENS_FAP");
  const fs::path file = env ? fs::path(env) : fs::path(FERI_SHARED_DIR) / "conformance" / "fap" / "xface-joy-crlf.fap";
  if (!fs::exists(file)) GTEST_SKIP() << file << " is absent";
  const fap::Stream s = fap::read_stream(file.string());
  const Rendered r = render_stream(s);
  const feri::render::LandmarkDetector det;
  const fs::path d = temp_dir() / "render-sensitivity";
  fs::create_directories(d);
  const Tracking base = track_render(r, d / "crf18.mp4", 18, {}, det);
  struct Change {
    const char* name;
    int crf;
    std::function<void(cv::Mat&)> change;
  };
  const Change changes[] = {
      {"crf 17", 17, {}},
      {"1% brighter", 18, [](cv::Mat& m) { m.convertTo(m, -1, 1.01, 0); }},
  };
  // The least r between the two trackings per FAP (xface joy's; regression guards a little
  // under what is reached). Two groups swing and have none, shortfalls of the tracker:
  // - the outer lower lip's middle (52, 57, 58): on a lip lowered fast both its flow and
  //   dlib lose it (dlib under-reads it), and which of two wrong places each render ends in
  //   is chance;
  // - the inner lip corners (6, 7, 12, 13): their windows take in the mouth's opening, whose
  //   end slides along the lips' line, so their flow steps by a different amount on each
  //   render and the fusion keeps the step within dlib_tolerance.
  const std::map<int, double> floors = {{3, 0.98},  {4, 0.93},  {5, 0.5},  {8, 0.9},   {9, 0.9},   {10, 0.55},
                                        {11, 0.55}, {19, 0.97}, {20, 0.97}, {51, 0.95}, {53, 0.95}, {54, 0.9},
                                        {55, 0.8},  {56, 0.9},  {59, 0.97}, {60, 0.75}};
  const bool joy = file.filename() == "xface-joy-crlf.fap";
  for (const Change& c : changes) {
    std::printf("--- %s against crf 18, %s\n", c.name, file.filename().c_str());
    const Tracking t = track_render(r, d / (std::string("changed-") + std::to_string(&c - changes) + ".mp4"), c.crf, c.change, det);
    const auto detections = [](const Tracking& x) {
      return std::count_if(x.track.frames.begin(), x.track.frames.end(), [](const feri::TrackedFrame& f) { return f.detected; });
    };
    std::printf("detections: %td and %td\n", detections(base), detections(t));
    print_stages(base, t, r, std::getenv("FERI_SENS_VERBOSE") != nullptr);
    const std::map<int, double> rab = print_faps(s, base, t);
    if (!joy) continue;
    for (const auto& [k, floor] : floors) {
      const auto it = rab.find(k);
      ASSERT_NE(it, rab.end()) << "FAP " << k << " does not move in " << file;
      EXPECT_GE(it->second, floor) << c.name << ": FAP " << k << " " << fap::fap_info(k).name
                                   << " differs between the two trackings";
    }
  }
  if (!std::getenv("FERI_TEST_KEEP")) fs::remove_all(d);
}
