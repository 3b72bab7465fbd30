// Shards, the records that make a batch resumable, the results file, the fit cache's
// lock and the Slurm script.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "feri/batch/fit_cache.h"
#include "feri/batch/record.h"
#include "feri/batch/results.h"
#include "feri/batch/shard.h"
#include "feri/batch/slurm.h"
#include "tests/scratch_dir.h"

namespace fs = std::filesystem;
using namespace feri::batch;

namespace {

void write(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

}  // namespace

TEST(Shard, ParsesAndSelectsEveryNthRow) {
  const Shard s = parse_shard("1/3");
  EXPECT_EQ(s.index, 1);
  EXPECT_EQ(s.count, 3);
  EXPECT_FALSE(s.contains(0));
  EXPECT_TRUE(s.contains(1));
  EXPECT_TRUE(s.contains(4));
  EXPECT_EQ(s.name(), "1/3");
  for (const char* bad : {"3/3", "-1/3", "1/0", "1", "1/", "/3", "a/b", "1/3x", " 1/3"})
    EXPECT_THROW(parse_shard(bad), std::invalid_argument) << bad;
}

TEST(Shard, TheShardsOfNCoverEveryRowOnce) {
  for (int row = 0; row < 50; ++row) {
    int owners = 0;
    for (int i = 0; i < 4; ++i) owners += Shard{i, 4}.contains(row);
    EXPECT_EQ(owners, 1) << row;
  }
}

TEST(InputsHash, LabelsAndBytesBothCount) {
  auto hex = [](std::initializer_list<std::pair<const char*, const char*>> parts) {
    InputsHash h;
    for (auto [l, b] : parts) h.add(l, b);
    return h.hex();
  };
  EXPECT_EQ(hex({{"a", "xy"}}), hex({{"a", "xy"}}));
  EXPECT_NE(hex({{"a", "xy"}}), hex({{"a", "xz"}}));
  EXPECT_NE(hex({{"a", "xy"}}), hex({{"b", "xy"}}));
  EXPECT_NE(hex({{"a", "x"}, {"a", "y"}}), hex({{"a", "xy"}, {"a", ""}}));
  EXPECT_EQ(hex({}).rfind("fnv1a64:", 0), 0u);
}

TEST(Record, DoneOnlyWithTheSameInputsAndTheSameOutput) {
  const ScratchDir s("feri-batch-parts");
  const fs::path out = s.dir / "a.mkv";
  EXPECT_FALSE(is_done(out, "h1", false));
  write(out, "video");
  EXPECT_FALSE(is_done(out, "h1", false));  // no record yet: an output of someone else
  write_record(out, "h1", false);
  EXPECT_TRUE(fs::exists(s.dir / ".a.mkv.feri-batch"));
  EXPECT_TRUE(is_done(out, "h1", false));
  EXPECT_FALSE(is_done(out, "h2", false));  // an input changed
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  write(out, "other video");
  EXPECT_FALSE(is_done(out, "h1", false));  // replaced since
  fs::remove(out);
  EXPECT_FALSE(is_done(out, "h1", false));
  write(record_path(out), "not json");
  EXPECT_FALSE(is_done(out, "h1", false));
  write_record(out, "h3", true);  // a frame sequence: the record alone
  EXPECT_TRUE(is_done(out, "h3", true));
  for (const auto& e : fs::directory_iterator(s.dir))  // no temporary file left
    EXPECT_EQ(e.path().filename(), ".a.mkv.feri-batch");
}

TEST(Results, OneJsonObjectPerLineFromManyThreads) {
  const ScratchDir s("feri-batch-parts");
  const fs::path p = s.dir / "r.jsonl";
  {
    ResultsFile f(p);
    std::vector<std::thread> ts;
    for (int t = 0; t < 4; ++t)
      ts.emplace_back([&, t] {
        for (int i = 0; i < 100; ++i) {
          Result r;
          r.row = t * 100 + i;
          r.status = "failed";
          r.error = std::string(300, 'x') + "\n\"quoted\"";
          f.append(r);
        }
      });
    for (auto& t : ts) t.join();
  }
  Result last;
  last.row = 400;
  last.status = "done";
  ResultsFile(p).append(last);  // appended, not replaced
  std::ifstream in(p);
  std::string line;
  std::vector<bool> seen(401);
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    seen.at(j.at("row").get<size_t>()) = true;
  }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), true), 401);
  EXPECT_THROW(ResultsFile(s.dir / "no" / "such.jsonl"), std::runtime_error);
}

TEST(FileLock, HoldersTakeTurns) {
  const ScratchDir s("feri-batch-parts");
  std::atomic<int> inside{0}, most{0};
  std::vector<std::thread> ts;
  for (int t = 0; t < 4; ++t)
    ts.emplace_back([&] {
      for (int i = 0; i < 10; ++i)
        with_file_lock(s.dir / "x.lock", [&] {
          most = std::max(most.load(), ++inside);
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
          --inside;
        });
    });
  for (auto& t : ts) t.join();
  EXPECT_EQ(most.load(), 1);
  EXPECT_THROW(with_file_lock(s.dir / "no" / "x.lock", [] {}), std::runtime_error);
}

TEST(Slurm, TheScriptRunsOneShardPerArrayTask) {
  SlurmPlan p;
  p.feri = "/opt/feri/bin/feri";
  p.manifest = "/data/it's/jobs.tsv";
  p.results = "/data/out";
  p.tasks = 8;
  p.jobs_per_task = 2;
  p.batch_args = {"--fit-cache", "/data/faces"};
  plan_resources(p, 25 * 60 * 100, 640 * 480, 100);
  const std::string s = sbatch_script(p);
  EXPECT_NE(s.find("#SBATCH --array=0-7\n"), std::string::npos) << s;
  EXPECT_NE(s.find("#SBATCH --cpus-per-task=2\n"), std::string::npos) << s;
  EXPECT_NE(s.find("--shard \"$SLURM_ARRAY_TASK_ID/8\" --jobs 2"), std::string::npos) << s;
  EXPECT_NE(s.find("'/data/it'\\''s/jobs.tsv'"), std::string::npos) << s;
  EXPECT_NE(s.find("'--fit-cache' '/data/faces'"), std::string::npos) << s;
  EXPECT_GT(p.memory_mb, 0);
  EXPECT_GE(p.minutes, 10);
  SlurmPlan longer = p;
  plan_resources(longer, 25 * 60 * 1000, 640 * 480, 100);
  EXPECT_GT(longer.minutes, p.minutes);  // more frames a shard, more time
  SlurmPlan bigger = p;
  plan_resources(bigger, 25 * 60 * 100, 3840 * 2160, 100);
  EXPECT_GT(bigger.memory_mb, p.memory_mb);  // larger pictures, more memory
  EXPECT_GT(bigger.minutes, p.minutes);
}
