#include "feri/batch/slurm.h"

#include <algorithm>
#include <cmath>

namespace feri::batch {

namespace {

// From renders of the default face on 2 cores (the figures are in the commit that set
// them): resident memory grows with the output picture; the CPU time with the frames, their
// size, and each job's set-up (loading its faces, opening its encoder).
constexpr double kBaseMb = 150;          // the program, its libraries, the mesh
constexpr double kJobMb = 20;            // one render beyond its pictures
constexpr double kMbPerMegapixel = 180;  // pictures in flight, per megapixel of output
constexpr double kCpuSecondsPerMegapixelFrame = 0.06;
constexpr double kCpuSecondsPerJob = 0.25;
// Slurm kills a task at its limits: room for slower nodes and fuller ones.
constexpr double kMemorySafety = 1.5, kTimeSafety = 3;

}  // namespace

void plan_resources(SlurmPlan& plan, long long frames, long long pixels, int jobs) {
  plan.jobs_per_task = std::max(1, plan.jobs_per_task);
  plan.cpus_per_task = std::max(plan.cpus_per_task, plan.jobs_per_task);
  const double megapixels = double(pixels) / 1e6;
  const double mb = (kBaseMb + plan.jobs_per_task * (kJobMb + kMbPerMegapixel * megapixels)) * kMemorySafety;
  plan.memory_mb = int(std::ceil(mb / 256) * 256);
  const double cpu_seconds = double(frames) * kCpuSecondsPerMegapixelFrame * megapixels + jobs * kCpuSecondsPerJob;
  plan.minutes = std::max(10, int(std::ceil(cpu_seconds * kTimeSafety / plan.cpus_per_task / 60)) + 5);  // + start-up, fits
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
  for (const std::string& a : p.batch_args) s.append(" ").append(shell_quote(a));
  return s.append("\n");
}

}  // namespace feri::batch
