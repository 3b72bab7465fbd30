// Running a checked batch (tools/batch_plan.h): the shard's jobs, K at once, each skipped
// when its record says it is done with the same inputs (feri/batch/record.h), else
// rendered atomically and recorded; one results line per job. A failed job never stops
// the others.
#pragma once

#include <filesystem>
#include <vector>

#include "feri/batch/shard.h"
#include "tools/batch_plan.h"

namespace feri::tools {

struct BatchRunOptions {
  batch::Shard shard;
  int jobs = 1;                        // renders at once
  std::filesystem::path results;       // JSON Lines, appended
  std::filesystem::path fit_cache;     // fitted photos, shared by shards
  bool progress = false;               // the jobs bar on stderr
};

struct BatchSummary {
  int done = 0, skipped = 0, failed = 0;
  int64_t frames = 0;               // rendered by this run
  double seconds = 0;               // wall time
  std::vector<int> failed_lines;    // ascending
};

BatchSummary run_batch(const BatchPlan& plan, const BatchRunOptions& options);

}  // namespace feri::tools
