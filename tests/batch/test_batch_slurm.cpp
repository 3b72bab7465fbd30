// `feri batch --submit` on a real one-node Slurm cluster started here (slurm_cluster.sh:
// munged, slurmctld and slurmd on localhost): the job array's tasks make the files a local
// run makes, byte for byte. Skips, saying why, where Slurm is not installed or cannot start.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "tests/batch/batch_test.h"

namespace fs = std::filesystem;
using namespace batch_test;

namespace {

class BatchSlurm : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / ("feri-batch-slurm-" + std::to_string(getpid()));
  fs::path cluster = dir / "cluster";
  bool started = false;
  void SetUp() override {
    fs::create_directories(dir);
    const std::string port = std::to_string(20000 + getpid() % 20000);
    const Outcome r = sh("PORT=" + port + " " FERI_SLURM_CLUSTER " start '" + cluster.string() + "'");
    if (!r.ok()) GTEST_SKIP() << "no Slurm cluster here (install munge, slurmctld, slurmd, slurm-client): " << r.out;
    started = true;
    setenv("SLURM_CONF", (cluster / "slurm.conf").c_str(), 1);
  }
  void TearDown() override {
    if (started) sh(FERI_SLURM_CLUSTER " stop '" + cluster.string() + "'");
    unsetenv("SLURM_CONF");
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  fs::path make_batch(const std::string& name, int jobs) {
    const fs::path d = dir / name;
    fs::create_directories(d / "out");
    std::ofstream m(d / "jobs.tsv");
    m << "fap\toutput\toptions\n";
    for (int i = 0; i < jobs; ++i) {
      const std::string n = std::string("u").append(std::to_string(i));
      write_fap(d / (n + ".fap"), 10 + i, i);
      m << n << ".fap\tout/" << n << ".mkv\t--size 96x112\n";
    }
    return d / "jobs.tsv";
  }
};

}  // namespace

TEST_F(BatchSlurm, AJobArrayMakesTheFilesOfALocalRun) {
  const int jobs = 5, tasks = 3;
  const fs::path local = make_batch("local", jobs), array = make_batch("array", jobs);
  const Outcome l = sh(std::string(FERI_BIN) + " batch '" + local.string() + "' -q");
  ASSERT_TRUE(l.ok()) << l.out;
  const Outcome s = sh(std::string(FERI_BIN) + " batch '" + array.string() + "' --submit --tasks " +
                       std::to_string(tasks) + " --fit-cache '" + (dir / "faces").string() + "'");
  ASSERT_TRUE(s.ok()) << s.out;
  const size_t at = s.out.find("Submitted batch job ");
  ASSERT_NE(at, std::string::npos) << s.out;
  const std::string id = std::to_string(std::atoll(s.out.c_str() + at + 20));
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!sh("squeue -h -j " + id).out.empty()) {
    ASSERT_LT(std::chrono::steady_clock::now(), give_up) << "the array did not finish: " << sh("squeue").out;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  for (int t = 0; t < tasks; ++t) {
    const std::string stem = "jobs.shard-" + std::to_string(t) + "-of-" + std::to_string(tasks);
    EXPECT_TRUE(fs::exists(array.parent_path() / (stem + ".results.jsonl")))
        << stem << "; the task's log: " << read(array.parent_path() / ("jobs.slurm-" + id + "-" + std::to_string(t) + ".log"));
  }
  for (int i = 0; i < jobs; ++i) {
    const std::string name = "out/u" + std::to_string(i) + ".mkv";
    const std::string a = read(local.parent_path() / name), b = read(array.parent_path() / name);
    ASSERT_GT(a.size(), 1000u) << name;
    EXPECT_TRUE(a == b) << name << " differs between the Slurm array and the local run";
  }
}
