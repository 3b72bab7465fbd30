// FAP text parsing and writing, and FBA bitstream encoding and decoding, on a generated 1-hour file (90,000 frames at
// 25 fps, 66 low-level FAPs each), against an iostream baseline in the same run: a
// getline + istringstream >> token reader, the way common FAP readers (Xface's among
// them) parse. Run: build/tests/bench/bench_fap
#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <unistd.h>

#include "fap/fap.h"

namespace {

const std::string& hour_file() {
  static const std::string text = [] {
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
        double lo = fap::fap_info(n).bidirectional ? -600.0 : 0.0;  // unidirectional FAPs stay >= 0
        f.v[size_t(n - 1)] = std::clamp(f.v[size_t(n - 1)] + step(rng), lo, 600.0);
      }
      s.frames.push_back(f);
    }
    return fap::write_string(s);
  }();
  return text;
}

const std::string& hour_path() {
  static const std::string path = [] {
    std::string p = "/tmp/feri_bench_hour_" + std::to_string(getpid()) + ".fap";
    std::ofstream(p, std::ios::binary) << hour_file();
    return p;
  }();
  return path;
}

void BM_ParseMemory(benchmark::State& st) {
  const std::string& t = hour_file();
  for (auto _ : st) {
    fap::Reader r = fap::Reader::from_memory(t, "hour.fap");
    fap::Frame f;
    double sum = 0;
    while (r.next(f)) sum += f.v[2];
    benchmark::DoNotOptimize(sum);
  }
  st.SetBytesProcessed(int64_t(st.iterations()) * int64_t(t.size()));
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
BENCHMARK(BM_ParseMemory)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_ParseFile)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_Write)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_FbaEncode)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK(BM_FbaDecode)->Unit(benchmark::kMillisecond)->MinTime(2);

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  std::remove(hour_path().c_str());
  return 0;
}
