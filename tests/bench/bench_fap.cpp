// FAP text parsing and writing, and FBA bitstream encoding and decoding, on a generated 1-hour file (90,000 frames at
// 25 fps, 66 low-level FAPs each), against an iostream baseline in the same run: a
// getline + istringstream >> token reader, the way common FAP readers (Xface's among
// them) parse. The in-memory parse, the file parse, and `feri check`, `info` and `dump`
// as whole processes (start-up included), on a clean file and on one where unidirectional
// FAPs go negative in most frames (warnings, as real files have).
// Run: build/tests/bench/bench_fap
// `bench_fap --write DIR` writes hour.fap and hour-warnings.fap there (for hyperfine) and exits.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "fap/fap.h"

extern char** environ;

namespace {

// warnings: unidirectional FAPs walk below 0 too (about half their values are negative).
std::string make_hour_file(bool warnings) {
  fap::Stream s;
  s.header.name = "bench hour";
  s.header.rate = {25, 1};
  s.header.declared = 90000;
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> step(-12, 12);
  fap::Frame f;
  for (int n = 3; n <= fap::kNumFaps; ++n) f.set(n, 0);
  s.frames.reserve(90000);
  for (int i = 0; i < 90000; ++i) {
    for (int n = 3; n <= fap::kNumFaps; ++n) {
      double lo = fap::fap_info(n).bidirectional || warnings ? -600.0 : 0.0;
      f.v[size_t(n - 1)] = std::clamp(f.v[size_t(n - 1)] + step(rng), lo, 600.0);
    }
    s.frames.push_back(f);
  }
  return fap::write_string(s);
}

const std::string& hour_file(bool warnings = false) {
  static const std::string clean = make_hour_file(false), warned = make_hour_file(true);
  return warnings ? warned : clean;
}

std::vector<std::string> written;  // removed at exit

const std::string& hour_path(bool warnings = false) {
  static const std::string clean = [] {
    std::string p = "/tmp/feri_bench_hour_" + std::to_string(getpid()) + ".fap";
    std::ofstream(p, std::ios::binary) << hour_file(false);
    written.push_back(p);
    return p;
  }();
  static const std::string warned = [] {
    std::string p = "/tmp/feri_bench_hour_warnings_" + std::to_string(getpid()) + ".fap";
    std::ofstream(p, std::ios::binary) << hour_file(true);
    written.push_back(p);
    return p;
  }();
  return warnings ? warned : clean;
}

// Runs `feri <command> <file>` with its output to /dev/null; returns its exit code.
int run_feri(const char* command, const std::string& file) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  std::string bin = FERI_BIN;
  std::vector<char*> argv = {bin.data(), const_cast<char*>(command), const_cast<char*>(file.c_str()), nullptr};
  pid_t pid;
  int rc = posix_spawn(&pid, bin.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void BM_ParseMemory(benchmark::State& st) {
  const bool warnings = st.range(0);
  const std::string& t = hour_file(warnings);
  fap::ReadOptions o;
  int64_t shown = 0;
  o.on_warning = [&](const fap::Diagnostic&) { ++shown; };
  for (auto _ : st) {
    fap::Reader r = fap::Reader::from_memory(t, "hour.fap", o);
    fap::Frame f;
    double sum = 0;
    while (r.next(f)) sum += f.v[2];
    benchmark::DoNotOptimize(sum);
  }
  st.SetBytesProcessed(int64_t(st.iterations()) * int64_t(t.size()));
  st.counters["shown"] = double(shown) / double(st.iterations());
}

void BM_ParseFile(benchmark::State& st) {
  const std::string& p = hour_path();
  for (auto _ : st) {
    fap::Reader r = fap::Reader::open(p);
    fap::Frame f;
    double sum = 0;
    while (r.next(f)) sum += f.v[2];
    benchmark::DoNotOptimize(sum);
  }
  st.SetBytesProcessed(int64_t(st.iterations()) * int64_t(hour_file().size()));
}

// The baseline: line by line with std::getline, tokens with istringstream >>.
void BM_BaselineIostream(benchmark::State& st) {
  const std::string& p = hour_path();
  for (auto _ : st) {
    std::ifstream in(p);
    std::string line;
    std::getline(in, line);  // header
    int mask[68];
    double sum = 0;
    while (std::getline(in, line)) {
      std::istringstream m(line);
      for (int& x : mask) m >> x;
      if (!std::getline(in, line)) break;
      std::istringstream v(line);
      int frame;
      v >> frame;
      for (int i = 0; i < 68; ++i)
        if (mask[i]) {
          int x;
          v >> x;
          sum += x;
        }
    }
    benchmark::DoNotOptimize(sum);
  }
  st.SetBytesProcessed(int64_t(st.iterations()) * int64_t(hour_file().size()));
}

// The commands as users run them: a whole process each, start-up included.
void BM_Command(benchmark::State& st, const char* command, bool warnings) {
  const std::string& p = hour_path(warnings);
  const int want = std::strcmp(command, "check") == 0 && warnings ? 3 : 0;
  for (auto _ : st)
    if (run_feri(command, p) != want) st.SkipWithError("feri exited with an unexpected code");
  st.SetBytesProcessed(int64_t(st.iterations()) * int64_t(hour_file(warnings).size()));
}

void BM_Write(benchmark::State& st) {
  fap::Stream s = fap::read_stream_from_memory(hour_file(), "hour.fap");
  std::FILE* devnull = std::fopen("/dev/null", "wb");
  for (auto _ : st) {
    fap::Writer w(devnull, fap::Dialect::Canonical);
    w.header(s.header);
    for (const fap::Frame& f : s.frames) w.frame(f);
    w.flush();
  }
  std::fclose(devnull);
  st.SetBytesProcessed(int64_t(st.iterations()) * int64_t(hour_file().size()));
}

// The FBA bitstream of the same hour at fap_quant 1: encode from frames in memory, and
// decode from memory, against the ASCII reader above. Counters: the stream's size, its
// bytes per second of animation, and the ratio to gzip -9 of the ASCII file.
const std::string& hour_fba() {
  static const std::string bytes = fap::write_fba(fap::read_stream_from_memory(hour_file(), "hour.fap"));
  return bytes;
}

double gzip_size() {
  static const double size = [] {
    std::FILE* p = popen(("gzip -9 -c '" + hour_path() + "' | wc -c").c_str(), "r");
    double n = 0;
    if (p && std::fscanf(p, "%lf", &n) != 1) n = 0;
    if (p) pclose(p);
    return n;
  }();
  return size;
}

void size_counters(benchmark::State& st) {
  const double seconds = 90000 / 25.0;
  st.counters["fba_bytes"] = double(hour_fba().size());
  st.counters["fba_bytes_per_s"] = double(hour_fba().size()) / seconds;
  st.counters["ascii_bytes"] = double(hour_file().size());
  if (gzip_size() > 0) st.counters["fba_to_gzip9"] = double(hour_fba().size()) / gzip_size();
}

void BM_FbaEncode(benchmark::State& st) {
  fap::Stream s = fap::read_stream_from_memory(hour_file(), "hour.fap");
  for (auto _ : st) {
    fap::FbaWriter w(nullptr);
    w.header(s.header);
    for (const fap::Frame& f : s.frames) w.frame(f);
    w.flush();
    benchmark::DoNotOptimize(w.bytes().size());
  }
  size_counters(st);
}

void BM_FbaDecode(benchmark::State& st) {
  const std::string& b = hour_fba();
  for (auto _ : st) {
    fap::FbaReader r = fap::FbaReader::from_memory(b, "hour.fba");
    fap::Frame f;
    double sum = 0;
    while (r.next(f)) sum += f.v[2];
    benchmark::DoNotOptimize(sum);
  }
  size_counters(st);
}

BENCHMARK(BM_BaselineIostream)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_ParseMemory)->Arg(0)->Arg(1)->ArgName("warnings")->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_ParseFile)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK_CAPTURE(BM_Command, check, "check", false)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);
BENCHMARK_CAPTURE(BM_Command, check_warnings, "check", true)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);
BENCHMARK_CAPTURE(BM_Command, info, "info", false)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);
BENCHMARK_CAPTURE(BM_Command, dump, "dump", false)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2);
BENCHMARK(BM_Write)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_FbaEncode)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_FbaDecode)->Unit(benchmark::kMillisecond)->MinTime(2);

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "--write") == 0) {
    for (bool w : {false, true})
      std::ofstream(std::string(argv[2]) + (w ? "/hour-warnings.fap" : "/hour.fap"), std::ios::binary) << hour_file(w);
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  for (const std::string& p : written) std::remove(p.c_str());
  return 0;
}
