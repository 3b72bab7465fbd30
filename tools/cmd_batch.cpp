// feri batch: the render jobs of a manifest (TSV or JSON Lines), checked up front, run a
// shard at a time, K at once, resumable; or the Slurm array script that runs every shard.
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <memory>
#include <thread>

#include "feri/batch/shard.h"
#include "feri/batch/slurm.h"
#include "render/data_paths.h"
#include "tools/batch_plan.h"
#include "tools/batch_run.h"
#include "tools/commands.h"

namespace feri::tools {
namespace fs = std::filesystem;
namespace {

struct BatchArgs {
  std::string manifest, shard, results, fit_cache;
  int jobs = 1, tasks = 0;
  bool slurm = false, submit = false, check_only = false, quiet = false, progress = false;
};

fs::path self_path() {
  char self[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n <= 0) return "feri";
  self[n] = 0;
  // feri-media runs batch, handed over by feri: the script calls feri, beside it.
  return fs::path(self).parent_path() / "feri";
}

fs::path default_results(const fs::path& manifest, const batch::Shard& s, bool sharded) {
  const std::string stem = manifest.stem().string();
  return manifest.parent_path() / (sharded ? stem + ".shard-" + std::to_string(s.index) + "-of-" +
                                                 std::to_string(s.count) + ".results.jsonl"
                                           : stem + ".results.jsonl");
}

int print_slurm(const BatchArgs& a, const BatchPlan& plan) {
  batch::SlurmPlan sp;
  sp.feri = self_path();
  sp.manifest = plan.manifest;
  sp.results = a.results.empty() ? plan.manifest.parent_path() : fs::absolute(a.results);
  const int rows = int(plan.jobs.size());
  sp.tasks = std::max(1, std::min(rows, a.tasks > 0 ? a.tasks : 16));
  sp.jobs_per_task = a.jobs;
  sp.batch_args = {"--fit-cache", a.fit_cache.empty() ? (data::cache_dir() / "faces").string() : fs::absolute(a.fit_cache).string(), "-q"};
  std::vector<long long> frames(size_t(sp.tasks), 0);
  long long pixels = 0;
  for (const PlannedJob& p : plan.jobs) {
    frames[size_t(p.job.row % sp.tasks)] += p.declared_frames > 0 ? p.declared_frames : 25 * 60;
    int w = 0, h = 0;  // without --size: a face a megapixel, more than most photos
    const long long px = std::sscanf(p.args.size.c_str(), "%dx%d", &w, &h) == 2 ? 1LL * w * h : 1000000LL;
    pixels = std::max(pixels, px * std::max<long long>(1, p.args.faces.size() + p.args.photos.size()));
  }
  batch::plan_resources(sp, *std::max_element(frames.begin(), frames.end()), pixels, (rows + sp.tasks - 1) / sp.tasks);
  const std::string script = batch::sbatch_script(sp);
  if (!a.submit) {
    std::fputs(script.c_str(), stdout);
    return 0;
  }
  FILE* sbatch = popen("sbatch", "w");
  if (!sbatch) throw Failure("cannot run sbatch (is Slurm installed here?)");
  std::fputs(script.c_str(), sbatch);
  const int status = pclose(sbatch);
  if (status != 0) throw Failure("sbatch refused the job array (its message is above)");
  return 0;
}

int run(const BatchArgs& a) {
  BatchRunOptions o;
  try {
    if (!a.shard.empty()) o.shard = batch::parse_shard(a.shard);
  } catch (const std::invalid_argument& e) {
    throw Failure(e.what(), 2);
  }
  const BatchPlan plan = plan_batch(a.manifest);
  if (!plan.errors.empty()) {
    std::fputs(batch::format_errors(a.manifest, plan.errors).c_str(), stderr);
    throw Failure(a.manifest + ": " + std::to_string(plan.errors.size()) + " problem(s); nothing was rendered", 2);
  }
  if ((a.slurm || a.submit) && plan.from_stdin)
    throw Failure("-: every Slurm task reads the manifest again: pass it as a file on the shared file system", 2);
  if (a.slurm || a.submit) return print_slurm(a, plan);
  if (a.check_only) {
    if (!a.quiet) std::fprintf(stderr, "feri: %s: %zu jobs, all checked\n", a.manifest.c_str(), plan.jobs.size());
    return 0;
  }
  o.jobs = a.jobs;
  o.results = a.results.empty() ? default_results(plan.manifest, o.shard, !a.shard.empty()) : fs::path(a.results);
  o.fit_cache = a.fit_cache.empty() ? data::cache_dir() / "faces" : fs::path(a.fit_cache);
  o.progress = a.progress || (!a.quiet && isatty(2));
  const BatchSummary s = run_batch(plan, o);
  if (!a.quiet || s.failed > 0) {
    std::string lines;
    for (int l : s.failed_lines) lines += (lines.empty() ? "" : ", ") + std::to_string(l);
    std::fprintf(stderr, "feri: batch %s%s: %d rendered (%lld frames), %d already done, %d failed%s; %.1f s; results in %s\n",
                 a.manifest.c_str(), a.shard.empty() ? "" : (" shard " + o.shard.name()).c_str(), s.done,
                 static_cast<long long>(s.frames), s.skipped, s.failed,
                 lines.empty() ? "" : (" (lines " + lines + ")").c_str(), s.seconds, o.results.c_str());
  }
  return s.failed == 0 ? 0 : 1;
}

}  // namespace

Action setup_batch(CLI::App& app) {
  auto a = std::make_shared<BatchArgs>();
  app.add_option("manifest", a->manifest,
                 "Jobs: TSV with a header row (fap, output; face: ';'-separated, empty = the default face; options: render's) or JSON Lines with the same keys; paths relative to its folder ('-' reads standard input: paths relative to the working folder, results in stdin.results.jsonl there)")
      ->required();
  app.add_option("--shard", a->shard, "I/N: run rows I, I+N, I+2N, ... (0 <= I < N)");
  app.add_option("-j,--jobs", a->jobs, "Renders at once (each warps on its share of the cores)")->check(CLI::Range(1, 256));
  app.add_option("--results", a->results,
                 "Results file (JSON Lines, appended; default MANIFEST-STEM[.shard-I-of-N].results.jsonl beside the manifest; with --slurm: the folder)");
  app.add_option("--fit-cache", a->fit_cache, "Folder of fitted photos shared by every shard (default: feri's cache folder's faces/)");
  app.add_flag("--check", a->check_only, "Check the manifest and stop");
  app.add_flag("--slurm", a->slurm, "Print the sbatch script of a job array, one task per shard");
  app.add_flag("--submit", a->submit, "Submit that script with sbatch");
  app.add_option("--tasks", a->tasks, "Array tasks (shards) for --slurm (default: 16, at most one per row)")->check(CLI::Range(1, 100000));
  app.add_flag("--progress", a->progress, "Show the progress bar even when standard error is not a terminal");
  app.add_flag("-q,--quiet", a->quiet, "No progress bar and no summary (failures are still told)");
  return [a] { return run(*a); };
}

}  // namespace feri::tools
