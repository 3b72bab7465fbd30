// The round trip on real motion (issue 20, part 1): FAPs tracked from a performer video
// with `feri track`, rendered on a photo with `feri render`, tracked back with
// `feri track --neutral-frame 0`. The second tracking should give back the first. Prints r,
// slope and RMS per FAP and face, and each half on its own: the renderer's landmark vertices
// encoded against the original, and the second tracking against those. The floors sit a
// little under what is reached today, so nothing slips back (they are a regression guard,
// not a goal: the goals are r >= 0.9 for every FAP). Only the command line is used,
// as a user would. Skips when the setup cache (scripts/setup) or dlib's model is absent.
// FERI_TEST_KEEP keeps the files, with the vertices beside the tracked landmarks.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <string>
#include <vector>

#include "fap/fap.h"
#include "render/data_paths.h"
#include "tests/track/closed_loop_util.h"

namespace fs = std::filesystem;
using feri::data::Item;

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitizer = true;
#else
constexpr bool kSanitizer = false;
#endif

// The 41 FAPs the tracker observes (feri::observable_faps): the second tracking must carry
// every one of them, in every frame.
const int kObservable[] = {3,  4,  5,  6,  7,  8,  9,  10, 11, 12, 13, 15, 19, 20, 21, 22, 31, 32, 33, 34, 35,
                           36, 37, 38, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64};

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

struct CmdResult {
  int status = -1;
  std::string output;
};
CmdResult feri(const std::string& args) {
  CmdResult r;
  FILE* p = popen((std::string(FERI_BIN) + " " + args + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) r.output.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// A stretch of a performer video: frames [first, first + count) of its tracking.
struct Clip {
  const char* tag;
  Item video;
  int first, count;
};

// The photos the motion is rendered on: the default face, and franck's own photo fitted.
struct Face {
  const char* tag;
  std::string render_args;  // "" for the default face, "--face model.json"
};

// The stretch as a FAP file the renderer starts from neutral: 10 frames ramp from all zeros
// (frame 0, the second tracking's neutral) to the stretch's first frame, then the stretch.
constexpr int kRamp = 10;
fap::Stream ramped(const fap::Stream& tracked, const Clip& c) {
  fap::Stream s;
  s.header.name = std::string("round-trip-") + c.tag;
  s.header.rate = {25, 1};
  s.header.rate_text = "25";
  const fap::Frame& start = tracked.frames[size_t(c.first)];
  for (int i = 0; i < kRamp; ++i) {
    fap::Frame f;
    for (int k : kObservable) f.set(k, std::round(start.value(k) * i / double(kRamp)));
    s.frames.push_back(f);
  }
  for (int i = 0; i < c.count; ++i) {
    fap::Frame f;
    for (int k : kObservable) f.set(k, tracked.frames[size_t(c.first + i)].value(k));
    s.frames.push_back(f);
  }
  for (size_t i = 0; i < s.frames.size(); ++i) s.frames[i].number = int64_t(i);
  s.header.declared = int64_t(s.frames.size());
  return s;
}

struct Figures {
  double r = 0, slope = 0, rms = 0;
  double rms_zero = 0;  // the RMS error of a tracker that outputs zeros
  double spread = 0;    // the standard deviation of the original
  // Each half on its own: the renderer's own landmark vertices encoded as the tracker encodes
  // its landmarks, against the original (the renderer and the encoder), and the second
  // tracking against those (the tracker on the picture).
  double render_r = 0, render_slope = 0, track_r = 0, track_slope = 0;
};
Figures compare(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = double(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double ab = 0, aa = 0, bb = 0, e = 0, z = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ab += (a[i] - ma) * (b[i] - mb), aa += (a[i] - ma) * (a[i] - ma), bb += (b[i] - mb) * (b[i] - mb);
    e += (a[i] - b[i]) * (a[i] - b[i]), z += a[i] * a[i];
  }
  Figures f;
  f.r = ab / std::sqrt(aa * bb);
  f.slope = aa > 0 ? ab / aa : 0.0;
  f.rms = std::sqrt(e / n);
  f.rms_zero = std::sqrt(z / n);
  f.spread = std::sqrt(aa / n);
  return f;
}

// Landmarks per frame as JSON (frames of 68 [x, y] in pixels), to set beside the landmarks
// of `feri track --curves`.
void write_landmarks(const fs::path& path, const std::vector<std::vector<cv::Point2f>>& frames) {
  std::ofstream o(path);
  o << "{\"frames\": [";
  for (size_t i = 0; i < frames.size(); ++i) {
    o << (i ? ",\n" : "") << "[";
    for (size_t j = 0; j < frames[i].size(); ++j) o << (j ? ", " : "") << "[" << frames[i][j].x << ", " << frames[i][j].y << "]";
    o << "]";
  }
  o << "]}\n";
}

class RoundTripReal : public ::testing::Test {
 public:
  using Results = std::map<std::string, std::map<int, Figures>>;  // face -> FAP -> figures

 protected:
  static void SetUpTestSuite() {
    if (run("render --help").status != 0) return;
    dir_ = fs::temp_directory_path() / ("feri-test-round-trip-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const auto photo = feri::data::find(Item::FranckPhoto);
    if (!photo || kSanitizer) return;
    const CmdResult r = feri("fit " + q(*photo) + " -q -o " + q(dir_ / "franck_01829.json"));
    if (r.status != 0) fit_error_ = r.output;
  }
  static void TearDownTestSuite() {
    if (!dir_.empty() && !std::getenv("FERI_TEST_KEEP")) fs::remove_all(dir_);
  }
  static CmdResult run(const std::string& args) { return feri(args); }

  // Tracks the clip's video, renders the stretch on each face, tracks it back and returns
  // the figures per face and FAP (only the stretch, not the ramp, is compared).
  void round_trip(const Clip& c, Results& out) {
    if (!feri::data::find(Item::DlibLandmarks)) {
      GTEST_SKIP() << "dlib's shape predictor is absent";
      return;
    }
    const auto video = feri::data::find(c.video);
    if (!video) {
      GTEST_SKIP() << feri::data::describe(c.video) << " is absent";
      return;
    }
    if (dir_.empty()) {
      ADD_FAILURE() << "`feri render` is not available";
      return;
    }
    if (!fit_error_.empty()) {
      ADD_FAILURE() << "feri fit franck_01829.jpg failed: " << fit_error_;
      return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const fs::path d = dir_ / c.tag;
    fs::create_directories(d);
    CmdResult r = feri("track " + q(*video) + " -q --max-frames " + std::to_string(c.first + c.count) + " -o " +
                       q(d / "first.fap"));
    if (r.status != 0) {
      ADD_FAILURE() << "feri track " << *video << ": " << r.output;
      return;
    }
    const fap::Stream first = fap::read_stream((d / "first.fap").string());
    if (first.frames.size() < size_t(c.first + c.count)) {
      ADD_FAILURE() << *video << " gave " << first.frames.size() << " frames, the clip needs " << c.first + c.count;
      return;
    }
    const fap::Stream s = ramped(first, c);
    std::ofstream(d / "in.fap") << fap::write_string(s);
    const Face faces[] = {{"grace_hopper", ""}, {"franck_01829", "--face " + q(dir_ / "franck_01829.json")}};
    auto face_model = [&](const Face& face) {
      return face.render_args.empty() ? feri::render::default_face()
                                      : feri::render::load_face_model(dir_ / "franck_01829.json");
    };
    for (const Face& face : faces) {
      if (kSanitizer && face.render_args != "") continue;
      const fs::path v = d / (std::string(face.tag) + ".mp4"), back_path = d / (std::string(face.tag) + ".fap");
      r = feri("render " + q(d / "in.fap") + " " + face.render_args + " -q -o " + q(v));
      if (r.status != 0) {
        ADD_FAILURE() << "feri render on " << face.tag << ": " << r.output;
        continue;
      }
      const std::string curves = std::getenv("FERI_TEST_KEEP") ? " --curves " + q(d / (std::string(face.tag) + ".json")) : "";
      // The render's flow has no drift, and dlib over-reads its head turns: the pose
      // tolerance for a rendered face.
      r = feri("track " + q(v) + " --neutral-frame 0 -q " + track_test::render_pose_tolerance() + curves + " -o " + q(back_path));
      if (r.status != 0) {
        ADD_FAILURE() << "feri track of the render on " << face.tag << ": " << r.output;
        continue;
      }
      const fap::Stream back = fap::read_stream(back_path.string());
      if (back.frames.size() != s.frames.size()) {
        ADD_FAILURE() << face.tag << ": " << back.frames.size() << " frames tracked back of " << s.frames.size();
        continue;
      }
      const track_test::RendererFace rf = track_test::renderer_face(face_model(face));
      const auto vertices = track_test::renderer_landmarks(rf, s);
      if (!curves.empty()) write_landmarks(d / (std::string(face.tag) + "-mesh.json"), vertices);
      const fap::Stream mesh = track_test::encode_landmarks(vertices, {rf.face.photo.width, rf.face.photo.height}, s);
      for (int k : kObservable) {
        std::vector<double> a, b, m;
        bool complete = true;
        for (size_t i = kRamp; i < s.frames.size(); ++i) {
          complete = complete && back.frames[i].has(k) && std::isfinite(back.frames[i].value(k));
          a.push_back(s.frames[i].value(k));
          b.push_back(back.frames[i].value(k));
          m.push_back(mesh.frames[i].value(k));
        }
        EXPECT_TRUE(complete) << c.tag << " on " << face.tag << ": FAP " << k << " missing or not finite";
        if (!complete) continue;
        Figures f = compare(a, b);
        const Figures rendered = compare(a, m), tracked = compare(m, b);
        f.render_r = rendered.r, f.render_slope = rendered.slope, f.track_r = tracked.r, f.track_slope = tracked.slope;
        out[face.tag][k] = f;
        // The renderer's half shows the real motion: what the round trip loses beyond this is
        // the tracker's. The eyelids' landmarks move about 0.8 of the lid middle in the
        // renderer (fap-influence.tsv and the spline), the floor of the slope. Not on the
        // sanitizer build's 2 s stretch, too short for figures.
        if (kSanitizer) continue;
        const std::string where = std::string(c.tag) + " on " + face.tag + ", the mesh's landmarks: FAP " + std::to_string(k);
        EXPECT_GE(rendered.r, 0.9) << where;
        EXPECT_GE(rendered.slope, 0.7) << where;
        EXPECT_LE(rendered.slope, 1.25) << where;
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    print(c, out, seconds);
  }

  static void print(const Clip& c, const Results& out, double seconds) {
    std::printf("round trip %s, frames %d-%d (%.1f s of motion), %.1f s to track, render and track back\n", c.tag,
                c.first, c.first + c.count - 1, c.count / 25.0, seconds);
    for (const auto& [face, figs] : out) {
      std::printf("  on %s:\n  FAP name                       r      slope  rms    rms(0)  spread | mesh r slope | tracker r slope\n",
                  face.c_str());
      std::vector<double> rs;
      int good = 0;
      for (const auto& [k, f] : figs) {
        std::printf("  %-3d %-24s %6.3f %6.2f %6.1f %7.1f %7.1f | %6.3f %5.2f | %6.3f %5.2f%s\n", k, fap::fap_info(k).name,
                    f.r, f.slope, f.rms, f.rms_zero, f.spread, f.render_r, f.render_slope, f.track_r, f.track_slope,
                    f.r >= 0.9 && f.slope >= 0.8 && f.slope <= 1.25 ? "" : "  *");
        if (std::isfinite(f.r)) rs.push_back(f.r);
        good += f.r >= 0.9;
      }
      std::sort(rs.begin(), rs.end());
      std::printf("  %s: %d of %zu FAPs at r >= 0.9, median r %.3f\n", face.c_str(), good, figs.size(),
                  rs.empty() ? NAN : rs[rs.size() / 2]);
    }
  }

  static fs::path dir_;
  static std::string fit_error_;
};
fs::path RoundTripReal::dir_;
std::string RoundTripReal::fit_error_;

// What is reached, per clip and face (measured, then lowered a little; the figures are in the
// commit that set them): how many FAPs
// come back at r >= 0.9, the median r, the mean over the 41 FAPs of the RMS error over the
// RMS error of a tracker that outputs zeros; and the FAPs that come back at r >= 0.9 with an
// error well below a zero tracker's, each with its least r and its largest RMS (1.3 times
// today's, in the FAP's units; every one under 0.8 times the zero tracker's).
struct Held {
  int fap;
  double min_r, max_rms;
};
struct Reached {
  const char* clip;
  const char* face;
  int at_09;
  double median_r, mean_rms_ratio;
  std::vector<Held> held;
};
const Reached kReached[] = {
{"franck", "franck_01829", 16, 0.85, 0.62, {{19, 0.87, 147}, {22, 0.87, 182}, {32, 0.94, 20}, {34, 0.95, 19}, {36, 0.92, 56}, {37, 0.89, 9}, {48, 0.95, 3650}, {49, 0.96, 4866}, {50, 0.96, 915}, {52, 0.88, 76}, {55, 0.91, 44}, {58, 0.88, 68}, {60, 0.87, 43}, {62, 0.92, 13}, {63, 0.92, 16}, {64, 0.95, 23}}},
{"franck", "grace_hopper", 31, 0.94, 0.47, {{3, 0.94, 36}, {5, 0.90, 47}, {7, 0.94, 54}, {10, 0.92, 39}, {11, 0.89, 49}, {12, 0.88, 41}, {13, 0.90, 38}, {15, 0.96, 41}, {19, 0.91, 148}, {20, 0.95, 139}, {22, 0.96, 115}, {31, 0.88, 17}, {32, 0.96, 20}, {33, 0.92, 26}, {34, 0.96, 9}, {35, 0.88, 39}, {37, 0.93, 9}, {38, 0.93, 9}, {48, 0.96, 2304}, {49, 0.96, 3682}, {50, 0.96, 1373}, {51, 0.94, 29}, {52, 0.93, 39}, {53, 0.94, 32}, {54, 0.96, 37}, {55, 0.95, 28}, {56, 0.95, 25}, {57, 0.96, 22}, {58, 0.88, 65}, {59, 0.93, 28}, {60, 0.94, 25}, {63, 0.92, 12}, {64, 0.95, 13}}},
{"cap12", "franck_01829", 28, 0.93, 0.46, {{3, 0.95, 46}, {5, 0.93, 59}, {10, 0.94, 55}, {11, 0.93, 62}, {12, 0.93, 60}, {13, 0.90, 55}, {19, 0.93, 80}, {20, 0.92, 50}, {21, 0.89, 116}, {22, 0.94, 96}, {31, 0.96, 11}, {32, 0.96, 11}, {33, 0.96, 18}, {34, 0.96, 15}, {35, 0.94, 53}, {37, 0.95, 9}, {38, 0.94, 11}, {48, 0.96, 2524}, {49, 0.96, 2766}, {50, 0.96, 600}, {51, 0.90, 28}, {52, 0.93, 52}, {55, 0.89, 42}, {56, 0.92, 31}, {57, 0.94, 50}, {58, 0.91, 65}, {59, 0.88, 177}, {63, 0.91, 21}, {64, 0.96, 14}}},
{"cap12", "grace_hopper", 27, 0.92, 0.57, {{3, 0.96, 34}, {5, 0.91, 64}, {7, 0.91, 68}, {10, 0.92, 61}, {11, 0.90, 65}, {13, 0.89, 55}, {15, 0.95, 22}, {20, 0.92, 58}, {21, 0.95, 94}, {31, 0.96, 13}, {32, 0.96, 12}, {33, 0.96, 23}, {34, 0.96, 16}, {35, 0.92, 62}, {37, 0.96, 9}, {38, 0.94, 10}, {48, 0.96, 3976}, {49, 0.96, 2170}, {50, 0.95, 880}, {52, 0.95, 53}, {54, 0.93, 35}, {56, 0.90, 36}, {57, 0.95, 32}, {58, 0.93, 52}, {63, 0.87, 28}, {64, 0.95, 16}}},
{"cap13", "franck_01829", 20, 0.89, 0.78, {{3, 0.94, 90}, {19, 0.87, 44}, {20, 0.90, 28}, {21, 0.95, 63}, {22, 0.95, 124}, {31, 0.96, 7}, {32, 0.96, 7}, {33, 0.96, 13}, {34, 0.96, 9}, {35, 0.96, 54}, {36, 0.93, 195}, {37, 0.95, 16}, {38, 0.91, 12}, {48, 0.95, 3181}, {49, 0.95, 2324}, {51, 0.94, 22}, {56, 0.89, 65}, {61, 0.92, 22}, {62, 0.94, 8}, {63, 0.88, 27}, {64, 0.95, 18}}},
{"cap13", "grace_hopper", 20, 0.89, 0.76, {{3, 0.96, 48}, {4, 0.90, 35}, {6, 0.88, 89}, {15, 0.95, 188}, {21, 0.96, 54}, {22, 0.95, 124}, {31, 0.96, 11}, {32, 0.96, 10}, {33, 0.96, 10}, {34, 0.96, 18}, {35, 0.96, 21}, {36, 0.93, 183}, {37, 0.96, 14}, {38, 0.95, 4}, {48, 0.95, 4122}, {49, 0.96, 1133}, {51, 0.92, 34}, {56, 0.88, 58}, {64, 0.95, 21}}},
};

void expect_reached(const char* clip, const RoundTripReal::Results& out) {
  for (const Reached& want : kReached) {
    if (std::string(want.clip) != clip) continue;
    const auto it = out.find(want.face);
    if (it == out.end()) {
      if (!kSanitizer) ADD_FAILURE() << clip << " on " << want.face << ": no figures";
      continue;
    }
    const auto& figs = it->second;
    const std::string where = std::string(clip) + " on " + want.face;
    std::vector<double> rs;
    int at_09 = 0;
    double ratio = 0;
    for (const auto& [k, f] : figs) {
      rs.push_back(std::isfinite(f.r) ? f.r : -1.0);
      at_09 += f.r >= 0.9;
      ratio += f.rms_zero > 0 ? f.rms / f.rms_zero : 0.0;
    }
    std::sort(rs.begin(), rs.end());
    EXPECT_EQ(figs.size(), std::size(kObservable)) << where;
    EXPECT_GE(at_09, want.at_09) << where << ": FAPs at r >= 0.9";
    EXPECT_GE(rs[rs.size() / 2], want.median_r) << where << ": median r";
    EXPECT_LE(ratio / double(figs.size()), want.mean_rms_ratio) << where << ": mean RMS over a zero tracker's";
    for (const Held& h : want.held) {
      const auto f = figs.find(h.fap);
      if (f == figs.end()) continue;  // counted above
      const char* name = fap::fap_info(h.fap).name;
      EXPECT_GE(f->second.r, h.min_r) << where << ": FAP " << h.fap << " " << name;
      EXPECT_LE(f->second.rms, h.max_rms) << where << ": FAP " << h.fap << " " << name;
      EXPECT_LT(f->second.rms, 0.8 * f->second.rms_zero) << where << ": FAP " << h.fap << " " << name
                                                         << " no better than a tracker that outputs zeros";
    }
  }
}

}  // namespace

// The sanitizer build (a Debug build, some 20 times slower) runs only a 2 s stretch of
// cap13 on the default face: the whole pipeline and the completeness checks, not the figures.
constexpr const char* kSanitizerNote =
    "sanitizer build: only a 2 s stretch of cap13 on the default face runs, and its figures are not checked";

TEST_F(RoundTripReal, Franck) {
  if (kSanitizer) GTEST_SKIP() << kSanitizerNote;
  // 10 s of talking, smiling and head motion, with the misread of frame 1153 (issue 20).
  const Clip c{"franck", Item::FranckVideo, 1050, 250};
  Results out;
  round_trip(c, out);
  if (IsSkipped() || HasFatalFailure()) return;
  expect_reached(c.tag, out);
}

TEST_F(RoundTripReal, Brows) {
  if (kSanitizer) GTEST_SKIP() << kSanitizerNote;
  // The stretch of cap12 where the brows move most, with large head turns.
  const Clip c{"cap12", Item::BrowsVideo, 400, 250};
  Results out;
  round_trip(c, out);
  if (IsSkipped() || HasFatalFailure()) return;
  expect_reached(c.tag, out);
}

TEST_F(RoundTripReal, Talk) {
  // The stretch of cap13 where the jaw moves most, with the head pitched.
  const Clip c = kSanitizer ? Clip{"cap13", Item::TalkVideo, 10, 50} : Clip{"cap13", Item::TalkVideo, 200, 250};
  Results out;
  round_trip(c, out);
  if (IsSkipped() || HasFatalFailure()) return;
  if (kSanitizer) {
    std::printf("%s\n", kSanitizerNote);
    return;
  }
  expect_reached(c.tag, out);
}
