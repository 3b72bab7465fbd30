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
    const fap::Header& h = r.header();
    Range ranges[fap::kNumFaps + 1];
    int64_t visemes = 0, expressions = 0;
    int64_t first = 0, last = 0;
    fap::Frame f;
    Planes planes;
    while (r.next(f)) {
      if (r.fba()) planes.add(r.fba()->plane(), f.number);
      if (r.frames_read() == 1) first = f.number;
      last = f.number;
      for (int n = 3; n <= fap::kNumFaps; ++n) {
        if (!f.has(n)) continue;
        Range& g = ranges[n];
        ++g.frames;
        g.min = std::min(g.min, f.value(n));
        g.max = std::max(g.max, f.value(n));
      }
      visemes += f.has(fap::kViseme) && (f.viseme.select1 || f.viseme.select2);
      expressions += f.has(fap::kExpression) && (f.expression.intensity1 || f.expression.intensity2);
    }
    int64_t frames = r.frames_read();
    double duration = double(frames) / h.rate.value();
    nlohmann::json fba;
    if (r.fba()) {
      planes.bits = r.fba()->bits_read();
      nlohmann::json runs = nlohmann::json::array();
      for (const Planes::Run& k : planes.runs)
        runs.push_back({{"kind", k.intra ? "intra" : "predictive"}, {"first_frame", k.first_frame}, {"planes", k.count}});
      fba = {{"bytes", (planes.bits + 7) / 8},
             {"bits_per_second", duration > 0 ? double(planes.bits) / duration : 0.0},
             {"intra_planes", planes.intra},
             {"predictive_planes", planes.predictive},
             {"fap_quant", planes.quants},
             {"planes", runs}};
    }
    nlohmann::json faps = nlohmann::json::array();
    int transmitted = 0, moving = 0;
    for (int n = 3; n <= fap::kNumFaps; ++n) {
      const Range& g = ranges[n];
      if (!g.frames) continue;
      ++transmitted;
      bool moves = g.min != 0 || g.max != 0;
      moving += moves;
      const fap::FapInfo& fi = fap::fap_info(n);
      faps.push_back({{"fap", n}, {"name", fi.name}, {"unit", fap::unit_name(fi.unit)}, {"frames", g.frames},
                      {"min", g.min}, {"max", g.max}, {"moves", moves}});
    }
    if (*json) {
      nlohmann::json j = {{"file", r.file()},
                          {"version", h.version},
                          {"name", h.name},
                          {"fps", h.rate.value()},
                          {"rate", {{"num", h.rate.num}, {"den", h.rate.den}}},
                          {"declared_frames", h.declared},
                          {"frames", frames},
                          {"first_frame_number", first},
                          {"last_frame_number", last},
                          {"duration_s", duration},
                          {"viseme_frames", visemes},
                          {"expression_frames", expressions},
                          {"warnings", r.warnings()},
                          {"faps", faps}};
      if (r.fba()) j["fba"] = fba;
      std::printf("%s\n", j.dump(2).c_str());
      return 0;
    }
    std::printf("file      %s\n", r.file().c_str());
    std::printf("version   %s\n", h.version.c_str());
    std::printf("name      %s\n", h.name.c_str());
    std::printf("rate      %s fps (%lld/%lld)\n", fap::format_rate(h.rate).c_str(), static_cast<long long>(h.rate.num),
                static_cast<long long>(h.rate.den));
    std::printf("frames    %lld (header declares %lld; numbers %lld..%lld)\n", static_cast<long long>(frames),
                static_cast<long long>(h.declared), static_cast<long long>(first), static_cast<long long>(last));
    std::printf("duration  %.3f s\n", duration);
    std::printf("visemes   %lld frames    expressions %lld frames\n", static_cast<long long>(visemes),
                static_cast<long long>(expressions));
    if (r.fba()) {
      std::string q;
      for (int x : planes.quants) q += (q.empty() ? "" : ", ") + std::to_string(x);
      std::printf("bitstream FBA, %lld bytes, %.0f bit/s, fap_quant %s\n", static_cast<long long>((planes.bits + 7) / 8),
                  duration > 0 ? double(planes.bits) / duration : 0.0, q.c_str());
      std::printf("planes    %lld intra, %lld predictive: %s\n", static_cast<long long>(planes.intra),
                  static_cast<long long>(planes.predictive), planes.summary().c_str());
    }
    std::printf("FAPs      %d transmitted, %d move\n", transmitted, moving);
    for (const auto& j : faps)
      std::printf("  %2d %-22s %-5s %8lld frames  %8g .. %-8g%s\n", j["fap"].get<int>(),
                  j["name"].get<std::string>().c_str(), j["unit"].get<std::string>().c_str(),
                  static_cast<long long>(j["frames"].get<int64_t>()), j["min"].get<double>(), j["max"].get<double>(),
                  j["moves"].get<bool>() ? "" : "  (still)");
    return 0;
  };
}

}  // namespace feri::tools
