// `feri batch --slurm`: the sbatch script of a Slurm job array whose task I runs
// `feri batch MANIFEST --shard I/N`, each task writing its own results file.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace feri::batch {

struct SlurmPlan {
  std::filesystem::path feri;      // the feri command, absolute (the nodes see the same file system)
  std::filesystem::path manifest;  // absolute
  std::filesystem::path results;   // folder of the per-task results files and Slurm's logs
  int tasks = 1;                   // array size N: shards 0/N .. N-1/N
  int jobs_per_task = 1;           // --jobs of each task
  int cpus_per_task = 1;
  int memory_mb = 1024;
  int minutes = 60;                // time limit of one task
  std::vector<std::string> batch_args;  // further `feri batch` options (--fit-cache ...)
};

// Resources of one task from the largest shard's work: its frames and jobs, and the
// largest output picture (width * height).
void plan_resources(SlurmPlan& plan, long long frames, long long pixels, int jobs);

std::string sbatch_script(const SlurmPlan& plan);

// Single-quoted for sh (a ' inside becomes '\'').
std::string shell_quote(const std::string& s);

}  // namespace feri::batch
