// Writes the FBA conformance streams of tests/vectors/fba (spec/fba-format.md lists them),
// each checked to decode within half a quantiser step of the frames it was made from.
// Their expected dumps are `feri dump` of each stream. Run:
//   build/tests/fap/make_fba_vectors tests/vectors/fba
//   for f in tests/vectors/fba/*.fba; do build/tools/feri dump "$f" -o "${f%.fba}.tsv"; done
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "fap/fap.h"

namespace {

namespace fs = std::filesystem;

fap::Stream frames(int count, std::initializer_list<int> faps, const std::function<double(int, int)>& value) {
  fap::Stream s;
  for (int i = 0; i < count; ++i) {
    fap::Frame f;
    f.number = i;
    for (int n : faps) f.set(n, value(i, n));
    s.frames.push_back(f);
  }
  return s;
}

double wave(int i, int n) { return std::round(120 * std::sin(0.21 * i + n) + (n % 5) * 7); }

bool write(const fs::path& dir, const std::string& name, const fap::Stream& s, fap::FbaOptions o = {}) {
  const std::string bytes = fap::write_fba(s, o);
  const fap::Stream d = fap::read_fba(bytes, name);
  bool ok = d.frames.size() == s.frames.size();
  for (size_t i = 0; ok && i < s.frames.size(); ++i) {
    ok = d.frames[i].mask == s.frames[i].mask && d.frames[i].viseme.select1 == s.frames[i].viseme.select1;
    for (int n = 3; ok && n <= fap::kNumFaps; ++n)
      if (s.frames[i].has(n))
        ok = std::fabs(d.frames[i].value(n) - s.frames[i].value(n)) <=
             (o.fap_quant ? fap::fap_info(n).quant_step * o.fap_quant / 2.0 : 0.0);
  }
  if (!ok) {
    std::fprintf(stderr, "make_fba_vectors: %s does not decode to its frames\n", name.c_str());
    return false;
  }
  std::ofstream(dir / (name + ".fba"), std::ios::binary) << bytes;
  std::printf("%-22s %6zu bytes, %zu frames\n", (name + ".fba").c_str(), bytes.size(), s.frames.size());
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_fba_vectors DIR\n");
    return 2;
  }
  const fs::path dir = argv[1];
  fs::create_directories(dir);
  bool ok = true;
  fap::FbaOptions o;

  // fap_mask_type 0 (groups 1, 4-6, 9, 10), 3 (group 10's ears in full... and group 7),
  // 1 (groups 2, 3, 8 in part); the same FAPs with 2. Each pair of streams moves
  // differently, so that no two expected dumps are the same.
  const std::initializer_list<int> masked = {3, 5, 19, 20, 48, 49, 50, 51, 52, 65, 66, 67, 68};
  ok &= write(dir, "mask_types_0_1_3", frames(6, masked, wave), o);
  o.partial_mask_type = 2;
  ok &= write(dir, "mask_type_2", frames(6, masked, [](int i, int n) { return wave(i + 6, n); }), o);
  o = {};

  ok &= write(dir, "new_ranges", frames(8, {3, 4, 31, 32}, wave), o);
  o.new_ranges = false;
  ok &= write(dir, "default_ranges", frames(8, {3, 4, 31, 32}, [](int i, int n) { return 3 * wave(i, n); }), o);
  o = {};

  fap::Stream skip = frames(5, {3, 19}, wave);
  const int64_t numbers[] = {0, 1, 5, 40, 41};  // gaps of 3 and 34 (15 + 15 + 4)
  for (size_t i = 0; i < 5; ++i) skip.frames[i].number = numbers[i];
  ok &= write(dir, "skip_frames", skip, o);

  // Intra planes each second: time codes 0:00:00 .. 0:00:03; then one at 1:02:03.
  o.intra_every = 25;
  ok &= write(dir, "time_code", frames(100, {3}, wave), o);
  fap::Stream late = frames(2, {3}, wave);
  late.frames[1].number = (3600 + 120 + 3) * 25;
  o.intra_every = 1;
  ok &= write(dir, "time_code_skip", late, o);
  o = {};
  o.time_code = false;
  ok &= write(dir, "no_time_code", frames(3, {3}, wave), o);
  o = {};

  for (auto [name, rate] : {std::pair{"rate_29_97", "29.97"}, {"rate_23_976", "23.976"}, {"rate_59_94", "59.94"},
                            {"rate_12_5", "12.5"}, {"rate_30", "30"}}) {
    fap::Stream s = frames(3, {3}, wave);
    s.header.rate = fap::parse_rate(rate);
    ok &= write(dir, name, s, o);
  }
  // A 30 fps stream without the frame rate: decoders read it as 25.
  fap::Stream unrated = frames(3, {3, 19}, wave);
  unrated.header.rate = {30, 1};
  o.frame_rate = false;
  ok &= write(dir, "no_frame_rate", unrated, o);
  o = {};

  fap::Stream high = frames(40, {3, 51}, wave);
  for (int i = 0; i < 40; ++i) {
    fap::Frame& f = high.frames[size_t(i)];
    f.mask.set(0);
    f.mask.set(1);
    f.viseme = {i % 15, (i + 4) % 15, (i * 5) % 64, i % 2};
    f.expression = {i % 7, (i * 3) % 64, (i + 2) % 7, 63 - (i * 3) % 64, i == 0, 1};
  }
  ok &= write(dir, "fap1_fap2", high, o);
  o.fap_quant = 5;
  ok &= write(dir, "fap1_fap2_quant5", high, o);
  o = {};

  fap::Stream all = frames(10, {}, wave);
  for (fap::Frame& f : all.frames)
    for (int n = 3; n <= fap::kNumFaps; ++n) f.set(n, wave(int(f.number), n));
  o.fap_quant = 0;
  ok &= write(dir, "quant_0", all, o);
  o.fap_quant = 31;
  ok &= write(dir, "quant_31", all, o);
  o = {};

  // Values at the bottom of wide ranges code as long runs of 0s: stuffing bits follow.
  fap::Stream stuffing = frames(2, {3, 4, 5, 6}, [](int, int n) { return 1800.0 * fap::fap_info(n).quant_step; });
  ok &= write(dir, "stuffing", stuffing, o);

  // 450 predictive planes of one 3661-symbol model: its total passes 16383 at the 398th.
  fap::Stream halving = frames(450, {3}, [](int i, int) { return double((i * 37) % 61 * (i % 2 ? 1 : -1)); });
  halving.frames[1].set(3, 1800);  // a change range of 1800 up and 1860 down at fap_quant 0
  o.fap_quant = 0;
  ok &= write(dir, "model_halving", halving, o);
  o = {};

  fap::Stream change = frames(12, {3, 4, 5}, wave);
  for (size_t i = 6; i < 12; ++i) {
    change.frames[i].mask.reset(3);
    change.frames[i].set(31, wave(int(i), 31));
  }
  ok &= write(dir, "mask_change", change, o);
  return ok ? 0 : 1;
}
