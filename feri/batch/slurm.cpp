#include "feri/batch/slurm.h"

#include <algorithm>
#include <cmath>

namespace feri::batch {

namespace {

// From `feri batch` runs on 2 cores (the figures are in the commit that set them): a
// render's resident memory is a base (libraries, the dlib model when fitting) plus a few
// pictures' worth per output pixel; throughput per core, kept low for slower nodes.
constexpr double kBaseMb = 400;
constexpr double kMbPerMegapixel = 120;
constexpr double kFramesPerCoreSecond = 40;
constexpr double kSafety = 2;  // Slurm kills a task at its limits: room for slower nodes

}  // namespace

void plan_resources(SlurmPlan& plan, long long frames, long long pixels) {
  plan.jobs_per_task = std::max(1, plan.jobs_per_task);
  plan.cpus_per_task = std::max(plan.cpus_per_task, plan.jobs_per_task);
  const double mb = (kBaseMb + kMbPerMegapixel * double(pixels) / 1e6) * plan.jobs_per_task * kSafety;
  plan.memory_mb = int(std::ceil(mb / 256) * 256);
  const double seconds = double(frames) / (kFramesPerCoreSecond * plan.cpus_per_task) * kSafety;
  plan.minutes = std::max(10, int(std::ceil(seconds / 60)) + 5);  // + start-up and fits
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string sbatch_script(const SlurmPlan& p) {
  const std::string n = std::to_string(p.tasks);
  const std::string stem = p.manifest.stem().string();
  std::string s = "#!/bin/sh\n";
  s += "#SBATCH --job-name=" + shell_quote("feri-" + stem) + "\n";
  s += "#SBATCH --array=0-" + std::to_string(p.tasks - 1) + "\n";
  s += "#SBATCH --ntasks=1\n";
  s += "#SBATCH --cpus-per-task=" + std::to_string(p.cpus_per_task) + "\n";
  s += "#SBATCH --mem=" + std::to_string(p.memory_mb) + "M\n";
  s += "#SBATCH --time=" + std::to_string(p.minutes) + "\n";
  s += "#SBATCH --output=" + shell_quote((p.results / (stem + ".slurm-%A-%a.log")).string()) + "\n";
  s += "# Task I renders rows I, I+" + n + ", ... of the manifest; a task that is run again\n";
  s += "# renders only what it has not finished. Collect: cat " +
       shell_quote((p.results / (stem + ".shard-*-of-" + n + ".results.jsonl")).string()) + "\n";
  s += "set -eu\n";
  s += "exec " + shell_quote(p.feri.string()) + " batch " + shell_quote(p.manifest.string()) +
       " --shard \"$SLURM_ARRAY_TASK_ID/" + n + "\" --jobs " + std::to_string(p.jobs_per_task) +
       " --results " + shell_quote(p.results.string()) + "/" + shell_quote(stem + ".shard-") +
       "\"$SLURM_ARRAY_TASK_ID\"" + shell_quote("-of-" + n + ".results.jsonl");
  for (const std::string& a : p.batch_args) s += " " + shell_quote(a);
  return s + "\n";
}

}  // namespace feri::batch
