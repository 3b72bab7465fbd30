#include "tools/batch_run.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <thread>

#include "feri/batch/fit_cache.h"
#include "feri/batch/record.h"
#include "feri/batch/results.h"
#include "render/data_paths.h"
#include "render/default_face.h"
#include "render/fit.h"
#include "render/video.h"
#include "tools/fap_input.h"
#include "tools/photo_input.h"
#include "tools/progress.h"

namespace feri::tools {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

// Messages and the progress bar share stderr: one at a time, the bar redrawn after.
class Console {
 public:
  Console(bool progress, int64_t total) : bar_(progress, "jobs"), total_(total) {}
  void note(const std::string& s) {
    std::lock_guard lock(m_);
    bar_.clear();
    std::fprintf(stderr, "feri: %s\n", s.c_str());
    bar_.update(done_, total_);
  }
  void job_ended() {
    std::lock_guard lock(m_);
    bar_.update(++done_, total_);
  }
  void end() {
    std::lock_guard lock(m_);
    bar_.end();
  }

 private:
  std::mutex m_;
  ProgressBar bar_;
  int64_t total_, done_ = 0;
};

// What a job is rendered from, hashed: the FAP file, every face file, the options as
// written, the files they name and the output kind.
std::string inputs_of(const PlannedJob& p, const std::string& default_face) {
  batch::InputsHash h;
  h.add("feri batch", "1");
  h.add_file("fap", p.args.fap);
  for (const std::string& f : p.args.faces) h.add_file("face", f);
  for (const std::string& f : p.args.photos) h.add_file("photo", f);
  if (p.args.faces.empty() && p.args.photos.empty()) h.add_file("default face", default_face);
  for (const std::string& o : p.job.options) h.add("option", o);
  if (!p.args.audio.empty()) h.add_file("audio", p.args.audio);
  if (!p.args.feri.empty() && p.args.feri != "default") h.add_file("feri", p.args.feri);
  h.add("kind", render::video_kind(p.args.output, p.args.kind).name);
  return h.hex();
}

// The default face, fitted (when not cached) by one process at a time.
render::FaceModel shared_default_face() {
  std::optional<render::LandmarkDetector> detector;
  render::FaceModel face;
  batch::with_file_lock(data::cache_dir() / "default-face.lock", [&] {
    face = render::default_face([&]() -> const render::LandmarkDetector& {
      if (!detector) detector.emplace();
      return *detector;
    });
  });
  return face;
}

class Worker {
 public:
  Worker(const BatchRunOptions& o, const render::FaceModel& default_face, Console& console)
      : o_(o), default_face_(default_face), console_(console) {}

  // Renders one job; the number of frames.
  int64_t render(const PlannedJob& p) {
    fap::Source reader = open_fap(p.args.fap);
    std::vector<render::FaceModel> faces;
    for (const std::string& f : p.args.faces) faces.push_back(render::load_face_model(f));
    for (const std::string& photo : p.args.photos)
      faces.push_back(batch::cached_fit(o_.fit_cache, photo, p.args.frame, [&] {
        console_.note("fitting " + photo);
        const PhotoInput in = read_photo_input(photo, p.args.frame, detector());
        return render::fit_face(in.bgr, in.photo, detector());
      }));
    if (faces.empty()) faces.push_back(default_face_);
    RenderArgs a = p.args;
    // K renders share the cores: each warps on its share unless the row says otherwise.
    if (a.threads == 0) a.threads = std::max(1, int(std::thread::hardware_concurrency()) / std::max(1, o_.jobs));
    const int line = p.job.line;
    return render_animation(a, reader, std::move(faces), [&]() -> const render::LandmarkDetector& { return detector(); },
                            false, [&](const std::string& w) { console_.note("warning: line " + std::to_string(line) + ": " + w); })
        .frames;
  }

 private:
  const render::LandmarkDetector& detector() {
    if (!detector_) detector_.emplace();
    return *detector_;
  }
  const BatchRunOptions& o_;
  const render::FaceModel& default_face_;
  Console& console_;
  std::optional<render::LandmarkDetector> detector_;  // dlib's detectors are not shared between threads
};

}  // namespace

BatchSummary run_batch(const BatchPlan& plan, const BatchRunOptions& o) {
  const auto t0 = Clock::now();
  std::vector<const PlannedJob*> mine;
  for (const PlannedJob& p : plan.jobs)
    if (o.shard.contains(p.job.row)) mine.push_back(&p);
  BatchSummary summary;
  if (mine.empty()) return summary;

  const bool need_default = std::any_of(mine.begin(), mine.end(), [](const PlannedJob* p) {
    return p->args.faces.empty() && p->args.photos.empty();
  });
  const render::FaceModel default_face = need_default ? shared_default_face() : render::FaceModel();
  const std::string default_face_file = need_default ? (data::cache_dir() / "default-face.json").string() : "";

  batch::ResultsFile results(o.results);
  Console console(o.progress, int64_t(mine.size()));
  std::mutex m;
  std::atomic<size_t> next{0};
  auto work = [&] {
    Worker worker(o, default_face, console);
    for (size_t i; (i = next++) < mine.size();) {
      const PlannedJob& p = *mine[i];
      batch::Result r;
      r.row = p.job.row;
      r.line = p.job.line;
      r.output = p.args.output;
      const auto start = Clock::now();
      try {
        r.inputs = inputs_of(p, default_face_file);
        if (batch::is_done(p.args.output, r.inputs, p.sequence)) {
          r.status = "skipped";
        } else {
          r.frames = worker.render(p);
          batch::write_record(p.args.output, r.inputs, p.sequence);
          r.status = "done";
        }
      } catch (const std::exception& e) {
        r.status = "failed";
        r.error = e.what();
        console.note("line " + std::to_string(r.line) + ": failed: " + r.error);
      }
      r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
      try {
        results.append(r);
      } catch (const std::exception& e) {  // the job's output stands; the summary still counts it
        console.note(e.what());
      }
      {
        std::lock_guard lock(m);
        summary.frames += r.frames;
        (r.status == "failed" ? summary.failed : r.status == "skipped" ? summary.skipped : summary.done)++;
        if (r.status == "failed") summary.failed_lines.push_back(r.line);
      }
      console.job_ended();
    }
  };
  std::vector<std::thread> threads;
  for (int k = 1; k < std::min<int>(o.jobs, int(mine.size())); ++k) threads.emplace_back(work);
  work();
  for (std::thread& t : threads) t.join();
  console.end();
  std::sort(summary.failed_lines.begin(), summary.failed_lines.end());
  summary.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return summary;
}

}  // namespace feri::tools
