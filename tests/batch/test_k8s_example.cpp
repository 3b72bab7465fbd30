// examples/k8s-indexed-job.yaml, read as Kubernetes reads it (YAML, through python3-yaml):
// an Indexed Job whose pods each run one shard, N of them for N completions; its command,
// run here for every index with /data a scratch folder, renders every row of a manifest once.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/batch/batch_test.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

const fs::path kExample = fs::path(FERI_EXAMPLES_DIR) / "k8s-indexed-job.yaml";

// The YAML as JSON; null (and the reason in `why`) where python3-yaml is missing.
json load_yaml(std::string& why) {
  const batch_test::Outcome r = batch_test::sh(
      "python3 -c 'import json, sys, yaml; print(json.dumps(yaml.safe_load(open(sys.argv[1]))))' '" +
          kExample.string() + "'");
  if (!r.ok()) {
    why = r.out;
    return nullptr;
  }
  return json::parse(r.out);
}

}  // namespace

TEST(KubernetesExample, IsAnIndexedJobWhosePodsRunOneShardEach) {
  std::string why;
  const json job = load_yaml(why);
  if (job.is_null()) GTEST_SKIP() << "cannot read YAML here (Debian: python3-yaml): " << why;
  EXPECT_EQ(job.at("apiVersion"), "batch/v1");
  EXPECT_EQ(job.at("kind"), "Job");
  const json& spec = job.at("spec");
  EXPECT_EQ(spec.at("completionMode"), "Indexed");
  const int n = spec.at("completions").get<int>();
  EXPECT_GE(n, 1);
  EXPECT_LE(spec.at("parallelism").get<int>(), n);
  const json& pod = spec.at("template").at("spec");
  EXPECT_NE(pod.at("restartPolicy"), "Always");  // a Job's pods must end
  ASSERT_EQ(pod.at("containers").size(), 1u);
  const json& c = pod.at("containers")[0];
  ASSERT_EQ(c.at("command"), json::array({"sh", "-c"}));
  const std::string script = c.at("args").at(0).get<std::string>();
  EXPECT_NE(script.find("--shard \"$JOB_COMPLETION_INDEX/" + std::to_string(n) + "\""), std::string::npos)
      << "the shard count must be the completions, " << n << ": " << script;
  const std::string cpus = c.at("resources").at("requests").at("cpu").get<std::string>();
  EXPECT_NE(script.find("--jobs " + cpus), std::string::npos) << "one render per requested CPU: " << script;
  bool data_mounted = false;
  for (const json& m : c.at("volumeMounts")) data_mounted |= m.at("mountPath") == "/data";
  EXPECT_TRUE(data_mounted);

  // Every pod's command, run here with /data a scratch folder and feri the built one.
  const fs::path data = fs::temp_directory_path() / ("feri-k8s-" + std::to_string(getpid()));
  fs::create_directories(data / "out");
  {
    std::ofstream m(data / "jobs.tsv");
    m << "fap\toutput\toptions\n";
    for (int i = 0; i < n + 2; ++i) {
      batch_test::write_fap(data / std::string("u").append(std::to_string(i)).append(".fap"), 2, i);
      m << "u" << i << ".fap\tout/u" << i << ".mkv\t--size 48x56\n";
    }
  }
  std::string local = script;
  for (size_t at; (at = local.find("/data")) != std::string::npos;) local.replace(at, 5, data.string());
  const std::string bin_dir = fs::path(FERI_BIN).parent_path().string();
  for (int i = 0; i < n; ++i) {
    const batch_test::Outcome r = batch_test::sh("PATH='" + bin_dir + "':\"$PATH\" JOB_COMPLETION_INDEX=" +
                                                 std::to_string(i) + " sh -c '" + local + "'");
    EXPECT_TRUE(r.ok()) << "index " << i << ": " << r.out;
  }
  for (int i = 0; i < n + 2; ++i) EXPECT_TRUE(fs::exists(data / "out" / std::string("u").append(std::to_string(i)).append(".mkv"))) << i;
  int lines = 0;
  for (int i = 0; i < n; ++i) {
    std::ifstream r(data / ("jobs.shard-" + std::to_string(i) + "-of-" + std::to_string(n) + ".results.jsonl"));
    for (std::string l; std::getline(r, l);) lines += json::parse(l).at("status") == "done";
  }
  EXPECT_EQ(lines, n + 2);  // every row once
  std::error_code ec;
  fs::remove_all(data, ec);
}
