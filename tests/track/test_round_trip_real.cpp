// The round trip on real motion (issue 20, part 1): FAPs tracked from a performer video
// with `feri track`, rendered on a photo with `feri render`, tracked back with
// `feri track --neutral-frame 0`. The second tracking should give back the first. Prints r,
// slope and RMS per FAP and face; the floors sit a little under what is reached today, so
// nothing slips back (they are a regression guard, not a goal: the goals are r >= 0.9
// for every FAP). Only the command line is used, as a user would. Skips when the setup cache
// (scripts/setup) or dlib's model is absent. FERI_TEST_KEEP keeps the files.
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
    for (const Face& face : faces) {
      if (kSanitizer && face.render_args != "") continue;
      const fs::path v = d / (std::string(face.tag) + ".mp4"), back_path = d / (std::string(face.tag) + ".fap");
      r = feri("render " + q(d / "in.fap") + " " + face.render_args + " -q -o " + q(v));
      if (r.status != 0) {
        ADD_FAILURE() << "feri render on " << face.tag << ": " << r.output;
        continue;
      }
      const std::string curves = std::getenv("FERI_TEST_KEEP") ? " --curves " + q(d / (std::string(face.tag) + ".json")) : "";
      r = feri("track " + q(v) + " --neutral-frame 0 -q" + curves + " -o " + q(back_path));
      if (r.status != 0) {
        ADD_FAILURE() << "feri track of the render on " << face.tag << ": " << r.output;
        continue;
      }
      const fap::Stream back = fap::read_stream(back_path.string());
      if (back.frames.size() != s.frames.size()) {
        ADD_FAILURE() << face.tag << ": " << back.frames.size() << " frames tracked back of " << s.frames.size();
        continue;
      }
      for (int k : kObservable) {
        std::vector<double> a, b;
        bool complete = true;
        for (size_t i = kRamp; i < s.frames.size(); ++i) {
          complete = complete && back.frames[i].has(k) && std::isfinite(back.frames[i].value(k));
          a.push_back(s.frames[i].value(k));
          b.push_back(back.frames[i].value(k));
        }
        EXPECT_TRUE(complete) << c.tag << " on " << face.tag << ": FAP " << k << " missing or not finite";
        if (complete) out[face.tag][k] = compare(a, b);
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    print(c, out, seconds);
  }

  static void print(const Clip& c, const Results& out, double seconds) {
    std::printf("round trip %s, frames %d-%d (%.1f s of motion), %.1f s to track, render and track back\n", c.tag,
                c.first, c.first + c.count - 1, c.count / 25.0, seconds);
    for (const auto& [face, figs] : out) {
      std::printf("  on %s:\n  FAP name                       r      slope  rms    rms(0)  spread\n", face.c_str());
      std::vector<double> rs;
      int good = 0;
      for (const auto& [k, f] : figs) {
        std::printf("  %-3d %-24s %6.3f %6.2f %6.1f %7.1f %7.1f%s\n", k, fap::fap_info(k).name, f.r, f.slope, f.rms,
                    f.rms_zero, f.spread, f.r >= 0.9 && f.slope >= 0.8 && f.slope <= 1.25 ? "" : "  *");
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
{"franck", "franck_01829", 18, 0.85, 0.73, {{19, 0.93, 198}, {20, 0.91, 186}, {21, 0.92, 153}, {22, 0.95, 195}, {31, 0.89, 14}, {32, 0.95, 10}, {33, 0.92, 15}, {34, 0.96, 12}, {36, 0.94, 56}, {37, 0.93, 15}, {38, 0.94, 17}, {48, 0.96, 2053}, {49, 0.96, 1946}, {50, 0.96, 1259}, {51, 0.91, 46}, {55, 0.87, 54}, {60, 0.87, 88}, {62, 0.91, 18}, {63, 0.94, 12}, {64, 0.95, 10}}},
{"franck", "grace_hopper", 20, 0.91, 0.69, {{3, 0.94, 42}, {7, 0.93, 49}, {15, 0.94, 104}, {32, 0.95, 20}, {34, 0.95, 24}, {36, 0.94, 32}, {37, 0.95, 10}, {38, 0.95, 18}, {48, 0.95, 4100}, {49, 0.96, 3035}, {50, 0.94, 1858}, {51, 0.91, 54}, {52, 0.92, 64}, {56, 0.88, 68}, {57, 0.91, 50}, {58, 0.92, 51}, {60, 0.90, 63}, {63, 0.90, 22}, {64, 0.94, 13}}},
{"cap12", "franck_01829", 32, 0.94, 0.46, {{3, 0.96, 45}, {4, 0.91, 34}, {8, 0.89, 62}, {9, 0.93, 42}, {10, 0.88, 101}, {12, 0.95, 77}, {19, 0.96, 84}, {21, 0.94, 75}, {22, 0.89, 79}, {31, 0.96, 10}, {32, 0.96, 9}, {33, 0.96, 11}, {34, 0.96, 13}, {35, 0.95, 110}, {37, 0.96, 9}, {38, 0.94, 9}, {48, 0.96, 1869}, {49, 0.96, 2887}, {50, 0.96, 478}, {51, 0.96, 19}, {52, 0.94, 45}, {53, 0.90, 64}, {54, 0.88, 45}, {55, 0.95, 25}, {56, 0.95, 20}, {57, 0.95, 44}, {58, 0.93, 61}, {59, 0.89, 103}, {62, 0.92, 16}, {63, 0.88, 22}, {64, 0.94, 13}}},
{"cap12", "grace_hopper", 28, 0.94, 0.51, {{3, 0.96, 27}, {6, 0.87, 80}, {7, 0.90, 34}, {10, 0.87, 102}, {15, 0.95, 18}, {19, 0.90, 123}, {21, 0.95, 76}, {22, 0.88, 114}, {31, 0.96, 9}, {32, 0.96, 11}, {33, 0.96, 16}, {34, 0.96, 11}, {35, 0.95, 54}, {37, 0.96, 8}, {38, 0.95, 6}, {48, 0.96, 2237}, {49, 0.96, 2127}, {50, 0.95, 709}, {51, 0.92, 41}, {52, 0.95, 59}, {53, 0.93, 80}, {54, 0.96, 59}, {55, 0.93, 42}, {56, 0.93, 35}, {57, 0.96, 38}, {58, 0.95, 38}, {60, 0.87, 72}, {64, 0.95, 13}}},
{"cap13", "franck_01829", 18, 0.86, 1.17, {{4, 0.92, 154}, {8, 0.92, 162}, {9, 0.93, 154}, {19, 0.93, 94}, {21, 0.96, 474}, {31, 0.96, 28}, {32, 0.96, 39}, {33, 0.95, 12}, {34, 0.95, 10}, {37, 0.96, 9}, {48, 0.96, 13056}, {49, 0.90, 2207}, {51, 0.94, 100}, {55, 0.94, 112}, {56, 0.95, 93}, {62, 0.94, 17}, {63, 0.96, 92}, {64, 0.89, 7}}},
{"cap13", "grace_hopper", 28, 0.93, 0.52, {{3, 0.94, 251}, {4, 0.95, 127}, {6, 0.87, 83}, {7, 0.89, 82}, {8, 0.94, 149}, {9, 0.94, 149}, {15, 0.95, 25}, {21, 0.89, 740}, {31, 0.96, 18}, {32, 0.96, 12}, {33, 0.95, 14}, {34, 0.96, 7}, {37, 0.95, 11}, {48, 0.96, 9743}, {49, 0.93, 1631}, {50, 0.89, 508}, {51, 0.93, 81}, {52, 0.92, 129}, {54, 0.95, 49}, {55, 0.87, 133}, {56, 0.95, 163}, {57, 0.87, 128}, {58, 0.93, 115}, {59, 0.92, 54}, {60, 0.87, 38}, {61, 0.89, 7}, {62, 0.87, 13}, {63, 0.96, 102}, {64, 0.92, 6}}},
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
