// feri info: what a FAP file holds, in text or JSON.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tools/commands.h"
#include "tools/fap_input.h"

namespace feri::tools {
namespace {

struct Range {
  int64_t frames = 0;  // frames that transmit the FAP
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
};

// FBA planes: the kinds in runs ("intra" x1, "predictive" x1023, ...) and the bits.
struct Planes {
  struct Run {
    bool intra;
    int64_t first_frame, count;
  };
  std::vector<Run> runs;
  int64_t intra = 0, predictive = 0, bits = 0;
  std::vector<int> quants;
  void add(const fap::FbaPlane& p, int64_t frame) {
    ++(p.intra ? intra : predictive);
    if (p.intra && std::find(quants.begin(), quants.end(), p.fap_quant) == quants.end()) quants.push_back(p.fap_quant);
    if (runs.empty() || runs.back().intra != p.intra || p.intra) runs.push_back({p.intra, frame, 0});
    ++runs.back().count;
  }
  std::string summary() const {
    std::string s;
    for (size_t i = 0; i < runs.size() && i < 12; ++i)
      s += std::string(i ? " " : "") + (runs[i].intra ? "I" : "P") + (runs[i].count > 1 ? "x" + std::to_string(runs[i].count) : "");
    if (runs.size() > 12) s += " ...";
    return s;
  }
};

// What one pass over the file finds.
struct Scan {
  Range ranges[fap::kNumFaps + 1];
  int64_t visemes = 0, expressions = 0;
  int64_t first = 0, last = 0, frames = 0;
  double duration = 0;
  Planes planes;
};

void scan(fap::Source& r, Scan& s) {
  fap::Frame f;
  while (r.next(f)) {
    if (r.fba()) s.planes.add(r.fba()->plane(), f.number);
    if (r.frames_read() == 1) s.first = f.number;
    s.last = f.number;
    for (int n = 3; n <= fap::kNumFaps; ++n) {
      if (!f.has(n)) continue;
      Range& g = s.ranges[n];
      ++g.frames;
      g.min = std::min(g.min, f.value(n));
      g.max = std::max(g.max, f.value(n));
    }
    s.visemes += f.has(fap::kViseme) && (f.viseme.select1 || f.viseme.select2);
    s.expressions += f.has(fap::kExpression) && (f.expression.intensity1 || f.expression.intensity2);
  }
  s.frames = r.frames_read();
  s.duration = double(s.frames) / r.header().rate.value();
  if (r.fba()) s.planes.bits = r.fba()->bits_read();
}

nlohmann::json fba_json(const Scan& s) {
  const Planes& planes = s.planes;
  nlohmann::json runs = nlohmann::json::array();
  for (const Planes::Run& k : planes.runs)
    runs.push_back({{"kind", k.intra ? "intra" : "predictive"}, {"first_frame", k.first_frame}, {"planes", k.count}});
  return {{"bytes", (planes.bits + 7) / 8},
          {"bits_per_second", s.duration > 0 ? double(planes.bits) / s.duration : 0.0},
          {"intra_planes", planes.intra},
          {"predictive_planes", planes.predictive},
          {"fap_quant", planes.quants},
          {"planes", runs}};
}

// One entry per transmitted FAP.
nlohmann::json faps_json(const Scan& s) {
  nlohmann::json faps = nlohmann::json::array();
  for (int n = 3; n <= fap::kNumFaps; ++n) {
    const Range& g = s.ranges[n];
    if (!g.frames) continue;
    const bool moves = g.min != 0 || g.max != 0;
    const fap::FapInfo& fi = fap::fap_info(n);
    faps.push_back({{"fap", n}, {"name", fi.name}, {"unit", fap::unit_name(fi.unit)}, {"frames", g.frames},
                    {"min", g.min}, {"max", g.max}, {"moves", moves}});
  }
  return faps;
}

void print_json(fap::Source& r, const Scan& s, const nlohmann::json& faps) {
  const fap::Header& h = r.header();
  nlohmann::json j = {{"file", r.file()},
                      {"version", h.version},
                      {"name", h.name},
                      {"fps", h.rate.value()},
                      {"rate", {{"num", h.rate.num}, {"den", h.rate.den}}},
                      {"declared_frames", h.declared},
                      {"frames", s.frames},
                      {"first_frame_number", s.first},
                      {"last_frame_number", s.last},
                      {"duration_s", s.duration},
                      {"viseme_frames", s.visemes},
                      {"expression_frames", s.expressions},
                      {"warnings", r.warnings()},
                      {"faps", faps}};
  if (r.fba()) j["fba"] = fba_json(s);
  std::printf("%s\n", j.dump(2).c_str());
}

void print_text(fap::Source& r, const Scan& s, const nlohmann::json& faps) {
  const fap::Header& h = r.header();
  std::printf("file      %s\n", r.file().c_str());
  std::printf("version   %s\n", h.version.c_str());
  std::printf("name      %s\n", h.name.c_str());
  std::printf("rate      %s fps (%lld/%lld)\n", fap::format_rate(h.rate).c_str(), static_cast<long long>(h.rate.num),
              static_cast<long long>(h.rate.den));
  std::printf("frames    %lld (header declares %lld; numbers %lld..%lld)\n", static_cast<long long>(s.frames),
              static_cast<long long>(h.declared), static_cast<long long>(s.first), static_cast<long long>(s.last));
  std::printf("duration  %.3f s\n", s.duration);
  std::printf("visemes   %lld frames    expressions %lld frames\n", static_cast<long long>(s.visemes),
              static_cast<long long>(s.expressions));
  if (r.fba()) {
    const Planes& planes = s.planes;
    std::string q;
    for (int x : planes.quants) q += (q.empty() ? "" : ", ") + std::to_string(x);
    std::printf("bitstream FBA, %lld bytes, %.0f bit/s, fap_quant %s\n", static_cast<long long>((planes.bits + 7) / 8),
                s.duration > 0 ? double(planes.bits) / s.duration : 0.0, q.c_str());
    std::printf("planes    %lld intra, %lld predictive: %s\n", static_cast<long long>(planes.intra),
                static_cast<long long>(planes.predictive), planes.summary().c_str());
  }
  int moving = 0;
  for (const auto& j : faps) moving += j["moves"].get<bool>();
  std::printf("FAPs      %d transmitted, %d move\n", int(faps.size()), moving);
  for (const auto& j : faps)
    std::printf("  %2d %-22s %-5s %8lld frames  %8g .. %-8g%s\n", j["fap"].get<int>(),
                j["name"].get<std::string>().c_str(), j["unit"].get<std::string>().c_str(),
                static_cast<long long>(j["frames"].get<int64_t>()), j["min"].get<double>(), j["max"].get<double>(),
                j["moves"].get<bool>() ? "" : "  (still)");
}

}  // namespace

Action setup_info(CLI::App& app) {
  auto in = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto strict = std::make_shared<bool>(false);
  app.add_option("file", *in, "FAP file ('-' reads standard input)")->required();
  app.add_flag("--json", *json, "Print JSON instead of text");
  app.add_flag("--strict", *strict, "Treat every tolerated deviation as an error");
  return [=] {
    fap::Source r = open_fap(*in, *strict);
    Scan s;
    scan(r, s);
    const nlohmann::json faps = faps_json(s);
    if (*json)
      print_json(r, s, faps);
    else
      print_text(r, s, faps);
    return 0;
  };
}

}  // namespace feri::tools
