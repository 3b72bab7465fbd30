// `feri batch` end to end: 4 shards as 4 processes make the files of one run, byte for
// byte (FFV1); a killed batch run again renders only what is missing and leaves nothing
// half-written; a bad manifest is refused up front with each line named; a failing job
// does not stop the others.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/batch/batch_test.h"

namespace fs = std::filesystem;
using namespace batch_test;

namespace {

std::string q(const fs::path& p) {
  std::string s(1, '\'');
  s.append(p.string()).append(1, '\'');
  return s;
}

std::vector<nlohmann::json> results(const fs::path& p) {
  std::vector<nlohmann::json> rs;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) rs.push_back(nlohmann::json::parse(line));
  return rs;
}

int count(const std::vector<nlohmann::json>& rs, const std::string& status) {
  return int(std::count_if(rs.begin(), rs.end(), [&](const auto& r) { return r["status"] == status; }));
}

class BatchCli : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / ("feri-batch-cli-" + std::to_string(getpid()));
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  // A folder with `jobs` FAP files and a TSV manifest rendering each to out/NAME.mkv.
  fs::path make_batch(const std::string& name, int jobs, int frames, const std::string& options = "--size 96x112") {
    const fs::path d = dir / name;
    fs::create_directories(d / "faps");
    fs::create_directories(d / "out");
    std::ofstream m(d / "jobs.tsv");
    m << "fap\toutput\tface\toptions\n";
    for (int i = 0; i < jobs; ++i) {
      write_fap(d / "faps" / std::string("u").append(std::to_string(i)).append(".fap"), frames + i, i);
      m << "faps/u" << i << ".fap\tout/u" << i << ".mkv\t\t" << options << "\n";
    }
    return d / "jobs.tsv";
  }
  static std::string batch(const fs::path& manifest, const std::string& args = "") {
    return std::string(FERI_BIN) + " batch " + q(manifest) + " -q " + args;
  }
};

}  // namespace

TEST_F(BatchCli, FourShardsAsFourProcessesMakeTheFilesOfOneRun) {
  const int jobs = 10;
  const fs::path one = make_batch("one", jobs, 12), four = make_batch("four", jobs, 12);
  const Outcome r = sh(batch(one, "--jobs 2"));
  ASSERT_TRUE(r.ok()) << r.out;
  std::vector<pid_t> shards;
  for (int i = 0; i < 4; ++i) {
    const pid_t pid = fork();
    if (pid == 0) {
      const std::string shard = std::to_string(i) + "/4";
      execl(FERI_BIN, FERI_BIN, "batch", four.c_str(), "--shard", shard.c_str(), "-q", static_cast<char*>(nullptr));
      _exit(127);
    }
    shards.push_back(pid);
  }
  for (pid_t pid : shards) {
    int status = 0;
    waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  std::vector<nlohmann::json> all;
  for (int i = 0; i < 4; ++i) {
    const auto rs = results(four.parent_path() / ("jobs.shard-" + std::to_string(i) + "-of-4.results.jsonl"));
    for (const auto& x : rs) EXPECT_EQ(x["row"].get<int>() % 4, i) << x;
    all.insert(all.end(), rs.begin(), rs.end());
  }
  EXPECT_EQ(count(all, "done"), jobs);
  EXPECT_EQ(count(results(one.parent_path() / "jobs.results.jsonl"), "done"), jobs);
  for (int i = 0; i < jobs; ++i) {
    const std::string name = "out/u" + std::to_string(i) + ".mkv";
    const std::string a = read(one.parent_path() / name), b = read(four.parent_path() / name);
    ASSERT_GT(a.size(), 1000u) << name;
    EXPECT_TRUE(a == b) << name << " differs between the sharded and the unsharded run";
  }
}

TEST_F(BatchCli, AKilledBatchRunAgainRendersOnlyWhatIsMissing) {
  const int jobs = 8;
  const fs::path m = make_batch("killed", jobs, 60, "--size 192x224");
  const fs::path res = m.parent_path() / "jobs.results.jsonl", out = m.parent_path() / "out";
  const pid_t pid = fork();
  if (pid == 0) {
    execl(FERI_BIN, FERI_BIN, "batch", m.c_str(), "-q", static_cast<char*>(nullptr));
    _exit(127);
  }
  // Killed (SIGKILL: no clean-up at all) once a few jobs are done and the next is under way.
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (results(res).size() < 3 && std::chrono::steady_clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the batch ended before it was killed: make its jobs longer";

  // Nothing half-written: every file is a finished output or its record, and every
  // output is whole (an FFV1 file that decodes is checked by the re-run comparing below).
  int finished = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    const std::string n = e.path().filename().string();
    const bool record = n.starts_with(".") && n.ends_with(".mkv.feri-batch");
    EXPECT_TRUE(record || (n.starts_with("u") && n.ends_with(".mkv"))) << "left behind: " << n;
    finished += record;
  }
  ASSERT_LT(finished, jobs);
  const size_t before = results(res).size();

  const Outcome again = sh(batch(m));
  ASSERT_TRUE(again.ok()) << again.out;
  const auto rs = results(res);
  const std::vector<nlohmann::json> second(rs.begin() + long(before), rs.end());
  EXPECT_EQ(int(second.size()), jobs);
  EXPECT_EQ(count(second, "skipped"), finished);
  EXPECT_EQ(count(second, "done"), jobs - finished);

  // The outputs equal a run that was never interrupted.
  const fs::path fresh = make_batch("fresh", jobs, 60, "--size 192x224");
  ASSERT_TRUE(sh(batch(fresh)).ok());
  for (int i = 0; i < jobs; ++i) {
    const std::string name = "out/u" + std::to_string(i) + ".mkv";
    EXPECT_TRUE(read(out.parent_path() / name) == read(fresh.parent_path() / name)) << name;
  }
  // A third run has nothing to do; a changed input is rendered again.
  write_fap(m.parent_path() / "faps" / "u2.fap", 30, 5);
  ASSERT_TRUE(sh(batch(m)).ok());
  const auto third = results(res);
  EXPECT_EQ(count({third.end() - jobs, third.end()}, "done"), 1);
}

TEST_F(BatchCli, ABadManifestIsRefusedUpFrontWithEachLineNamed) {
  const fs::path m = make_batch("bad", 2, 5);
  {
    std::ofstream o(m, std::ios::app);
    o << "faps/missing.fap\tout/m.mkv\t\t\n";        // line 4
    o << "faps/u0.fap\tout/x.mkv\t\t--colour red\n";  // line 5
    o << "faps/u1.fap\tout/u0.mkv\t\t\n";             // line 6: line 2's output
  }
  const Outcome r = sh(batch(m));
  EXPECT_EQ(r.code(), 2) << r.out;
  const std::string name = m.string();
  EXPECT_NE(r.out.find(name + ":4: FAP file " + (m.parent_path() / "faps/missing.fap").string() + " does not exist"),
            std::string::npos) << r.out;
  EXPECT_NE(r.out.find(name + ":5: options: unknown render option --colour"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(name + ":6: output " + (m.parent_path() / "out/u0.mkv").string() + " is also the output of line 2"),
            std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nothing was rendered"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::is_empty(m.parent_path() / "out"));
  EXPECT_FALSE(fs::exists(m.parent_path() / "jobs.results.jsonl"));
}

TEST_F(BatchCli, AFailedJobDoesNotStopTheOthers) {
  const fs::path m = make_batch("failing", 3, 5);
  {
    std::ofstream o(m.parent_path() / "faps" / "u1.fap");  // a good header, then a bad frame
    o << "2.1 bad 25 3\n" << std::string(68 * 2 - 1, ' ') << "\n";
    o.close();
    std::ofstream j(m.parent_path() / "jobs.jsonl");
    j << R"({"fap": "faps/u0.fap", "output": "out/j0.mkv", "options": ["--size", "96x112"]})" << "\n"
      << R"({"fap": "faps/u1.fap", "output": "out/j1.mkv"})" << "\n"
      << R"({"fap": "faps/u2.fap", "output": "out/j2.mkv", "options": "--size 96x112"})" << "\n";
  }
  const fs::path jl = m.parent_path() / "jobs.jsonl";
  const Outcome r = sh(batch(jl, "--jobs 2"));
  EXPECT_EQ(r.code(), 1) << r.out;
  EXPECT_NE(r.out.find("1 failed (lines 2)"), std::string::npos) << r.out;
  const auto rs = results(m.parent_path() / "jobs.results.jsonl");
  ASSERT_EQ(rs.size(), 3u);
  for (const auto& x : rs) {
    EXPECT_EQ(x["status"], x["line"] == 2 ? "failed" : "done") << x;
    if (x["line"] == 2) {
      EXPECT_NE(x["error"].get<std::string>().find("u1.fap"), std::string::npos) << x;
    }
  }
  EXPECT_TRUE(fs::exists(m.parent_path() / "out/j0.mkv"));
  EXPECT_FALSE(fs::exists(m.parent_path() / "out/j1.mkv"));
  EXPECT_TRUE(fs::exists(m.parent_path() / "out/j2.mkv"));
}

// A manifest on standard input: paths and the results file are the working folder's; a
// Slurm array, whose tasks read the manifest again, needs a file.
TEST_F(BatchCli, AManifestFromStandardInputWorksInTheWorkingFolder) {
  const fs::path m = make_batch("stdin", 2, 4);
  const std::string in_folder = "cd " + q(m.parent_path()) + " && " + FERI_BIN + " batch - -q";
  Outcome r = sh(in_folder + " < " + q(m));
  ASSERT_EQ(r.code(), 0) << r.out;
  EXPECT_TRUE(fs::is_regular_file(m.parent_path() / "out/u0.mkv"));
  EXPECT_TRUE(fs::is_regular_file(m.parent_path() / "out/u1.mkv"));
  const auto rs = results(m.parent_path() / "stdin.results.jsonl");
  EXPECT_EQ(count(rs, "done"), 2);
  r = sh(in_folder + " < " + q(m));  // resumable as a file's
  ASSERT_EQ(r.code(), 0) << r.out;
  EXPECT_EQ(count(results(m.parent_path() / "stdin.results.jsonl"), "skipped"), 2);

  r = sh(in_folder + " --slurm < " + q(m));
  EXPECT_EQ(r.code(), 2) << r.out;
  EXPECT_NE(r.out.find("-: every Slurm task reads the manifest again"), std::string::npos) << r.out;
  std::ofstream(dir / "bad.tsv") << "fap\toutput\nnone.fap\tx.mkv\n";
  r = sh(in_folder + " < " + q(dir / "bad.tsv"));
  EXPECT_EQ(r.code(), 2) << r.out;
  EXPECT_NE(r.out.find("-:2: FAP file " + (m.parent_path() / "none.fap").string() + " does not exist"), std::string::npos)
      << r.out;
}
