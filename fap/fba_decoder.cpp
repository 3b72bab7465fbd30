// The FBA decoder: face object planes to frames (spec/fba-format.md). It reports what was
// transmitted: FAPs outside the intra plane's mask stay masked, and the Resolver's policies
// decide the rest, as for .fap files.
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "fap/fba_internal.h"

namespace fap {
using namespace fba;

struct FbaReader::Impl {
  std::string file;
  std::FILE* owned = nullptr;
  BitReader r;
  Header h;
  FbaPlane plane;
  int64_t frames = 0, number = -1;
  bool ended = false;
  bool peeked = false;  // the first frame is decoded at open, for the header's rate
  Frame first;
  FbaPlane first_plane;

  // The last intra plane's state.
  bool have_intra = false;
  int fap_quant = 0;
  std::bitset<kNumFaps> mask;
  std::array<int, kNumFaps> imax{}, imin{}, pmax{}, pmin{};
  std::array<int64_t, kNumFaps> level{};  // reconstructed values in levels
  std::array<int, kNumFaps> step{};       // each FAP's quantiser step at this fap_quant
  std::array<Model, kNumFaps> pmodel;
  std::array<Model, 3> vis;
  std::array<Model, 4> expr;

  Impl(std::string name, const uint8_t* data, size_t size) : file(std::move(name)), r(data, size) {}
  Impl(std::string name, std::FILE* f, bool own) : file(std::move(name)), owned(own ? f : nullptr), r(f) {}
  ~Impl() {
    if (owned) std::fclose(owned);
  }

  [[noreturn]] void fail(const char* code, uint64_t bit, const std::string& what) const {
    Diagnostic d;
    d.file = file;
    d.code = code;
    d.message = "bit " + std::to_string(bit) + ": " + what;
    throw ParseError(d);
  }
  uint32_t get(int nbits, const char* what) {
    uint32_t v = r.get(nbits);
    if (r.past_end()) fail("E21", r.pos() - uint64_t(nbits), std::string("the data ends inside ") + what);
    return v;
  }
  void marker(const char* what) {
    uint64_t at = r.pos();
    if (!get(1, what)) fail("E23", at, std::string("a marker bit is 0 in ") + what);
  }

  void start();
  bool skip_start_codes();  // false at the end of the sequence
  void read_header();
  void read_masks_and_ranges();
  void segment_end(ArithDecoder& a, const char* what);
  void read_fap12(Frame& f, bool intra);
  void read_low_level(Frame& f, bool intra);
  bool decode(Frame& f);
  bool next(Frame& f) {
    if (peeked) {
      peeked = false;
      f = first;
      std::swap(plane, first_plane);
      return true;
    }
    return decode(f);
  }
};

void FbaReader::Impl::start() {
  uint32_t code = r.get(32);
  if (r.past_end() || (code != kFaceObjectStart && code != kOldFaceObjectStart)) {
    char hex[16];
    std::snprintf(hex, sizeof hex, "0x%08X", code);
    fail("E20", 0, r.past_end() ? std::string("too short for an FBA stream")
                                : std::string("not an FBA stream: the start code is ") + hex + ", not 0x000001BA");
  }
  h.version = "fba";
  h.name = file == "-" ? "stdin" : std::filesystem::path(file).stem().string();
  h.rate = {25, 1};
  h.rate_text = "25";
  h.declared = 0;
  if (decode(first)) {
    peeked = true;
    first_plane = plane;
  }
}

// Between planes: stuffing to the byte boundary, then a start code, may appear.
bool FbaReader::Impl::skip_start_codes() {
  for (;;) {
    const uint64_t p = r.pos();
    const uint64_t aligned = (p + 7) / 8 * 8, stuffed = p / 8 * 8 + 8;
    // Stuffing is a 0 then 1s up to the boundary (a whole 0x7F when aligned).
    auto stuffing_ok = [&] {
      if (r.peek(1, p) != 0) return false;
      for (uint64_t b = p + 1; b < stuffed; ++b)
        if (r.peek(1, b) != 1) return false;
      return true;
    };
    uint64_t at = 0;
    uint32_t code = 0;
    if (p == aligned && (code = r.peek(32, p)) >> 8 == 1) {
      at = p;
    } else if (stuffing_ok() && (code = r.peek(32, stuffed)) >> 8 == 1) {
      at = stuffed;
    } else {
      return true;
    }
    r.seek(at + 32);
    if (r.past_end()) fail("E21", at, "the data ends inside a start code");
    if (code == kSequenceEnd) return false;
    if (code != kPlaneStart && code != kOldPlaneStart) {
      char hex[16];
      std::snprintf(hex, sizeof hex, "0x%08X", code);
      fail("E20", at, std::string("unexpected start code ") + hex + " between planes");
    }
  }
}

void FbaReader::Impl::read_header() {
  plane = {};
  plane.first_bit = int64_t(r.pos());
  plane.intra = get(1, "a plane header");
  const uint64_t mask_at = r.pos();
  const uint32_t paramset = get(2, "a plane header");
  if (paramset != 1) fail("E26", mask_at, "face_paramset_mask " + std::to_string(paramset) + ": only FAPs (1) are supported");
  if (plane.intra) {
    if (get(1, "a plane header")) {
      RateCode c;
      c.frame_rate = int(get(8, "the frame rate"));
      c.seconds = int(get(4, "the frame rate"));
      c.offset = int(get(1, "the frame rate"));
      plane.has_rate = true;
      plane.rate = rate_of(c);
      if (plane.rate.num == 0) fail("E27", r.pos() - 13, "a frame rate of 0");
    }
    if (get(1, "a plane header")) {
      plane.has_time_code = true;
      plane.hours = int(get(5, "the time code"));
      plane.minutes = int(get(6, "the time code"));
      marker("the time code");
      plane.seconds = int(get(6, "the time code"));
      if (plane.minutes > 59 || plane.seconds > 59) fail("E27", r.pos() - 13, "a time code beyond 59 minutes or seconds");
    }
  }
  if (get(1, "a plane header")) {
    uint32_t c;
    do {
      c = get(4, "skip_frames");
      plane.skipped += c;
      if (plane.skipped > kSkipLimit) fail("E27", r.pos() - 4, "skip_frames beyond 2^30");
    } while (c == 15);
  }
}

void FbaReader::Impl::read_masks_and_ranges() {
  const uint64_t quant_at = r.pos();
  fap_quant = int(get(5, "fap_quant"));
  plane.fap_quant = fap_quant;
  mask.reset();
  for (int g = 0; g < kGroups; ++g) {
    marker("the mask");
    const uint32_t type = get(2, "the mask");
    for (int j = 0; j < kGroupSize[size_t(g)]; ++j) {
      const bool on = type == 3 || ((type == 1 || type == 2) && get(1, "the mask"));
      mask[size_t(kGroupFirst[size_t(g)] + j - 1)] = on;
    }
  }
  get(1, "suggested_gender");
  const uint64_t coding_at = r.pos();
  if (get(1, "coding_type")) fail("E26", coding_at, "coding_type 1 (DCT): only predictive coding is supported");
  bool flag[4];
  for (bool& b : flag) b = get(1, "the range flags");
  std::array<int, kNumFaps>* out[4] = {&imax, &imin, &pmax, &pmin};
  for (int n = 3; n <= kNumFaps; ++n) {
    const FapInfo& fi = fap_info(n);
    const size_t i = size_t(n - 1);
    step[i] = step_of(n, fap_quant);
    imax[i] = imin[i] = default_levels(fi.intra_max, fap_quant);
    pmax[i] = pmin[i] = default_levels(fi.inter_max, fap_quant);
  }
  for (int k = 0; k < 4; ++k) {
    if (!flag[k]) continue;
    for (int g = 1; g < kGroups; ++g)
      for (int j = 0; j < kGroupSize[size_t(g)]; ++j) {
        const int n = kGroupFirst[size_t(g)] + j;
        if (j % 4 == 0) marker("the ranges");
        if (mask[size_t(n - 1)]) (*out[k])[size_t(n - 1)] = range_levels(int(get(5, "the ranges")), fap_quant);
      }
  }
  for (int n = 3; n <= kNumFaps; ++n) {
    const size_t i = size_t(n - 1);
    if (!mask[i]) continue;
    try {
      Model check(imax[i] + imin[i] + 1, false);
      pmodel[i] = Model(pmax[i] + pmin[i] + 1, true);
    } catch (const std::invalid_argument& e) {
      fail("E24", quant_at, std::string("FAP ") + std::to_string(n) + "'s range makes " + e.what());
    }
  }
  const int top = intensity_levels(fap_quant);
  vis = {Model(kNumVisemes, true), Model(kNumVisemes, true), Model(top + 1, true)};
  expr = {Model(kNumExpressions, true), Model(top + 1, true), Model(kNumExpressions, true), Model(top + 1, true)};
  have_intra = true;
}

void FbaReader::Impl::segment_end(ArithDecoder& a, const char* what) {
  const uint64_t bad = a.finish();
  if (r.past_end()) fail("E22", r.pos(), std::string("the arithmetic-coded ") + what + " runs past the end of the data");
  if (bad != UINT64_MAX) fail("E23", bad, std::string("a stuffing bit is 0 in the ") + what);
}

void FbaReader::Impl::read_fap12(Frame& f, bool intra) {
  const int top = intensity_levels(fap_quant), step = fap_quant == 0 ? 1 : fap_quant;
  auto value = [&](int level) { return std::min(63, level * step); };
  if (mask[0]) {
    Model u[3] = {Model(kNumVisemes, false), Model(kNumVisemes, false), Model(top + 1, false)};
    Model* m = intra ? u : vis.data();
    ArithDecoder a(r);
    f.viseme.select1 = a.decode(m[0]);
    f.viseme.select2 = a.decode(m[1]);
    f.viseme.blend = value(a.decode(m[2]));
    segment_end(a, "FAP 1 segment");
    f.viseme.def = int(get(1, "FAP 1"));
  }
  if (mask[1]) {
    Model u[4] = {Model(kNumExpressions, false), Model(top + 1, false), Model(kNumExpressions, false),
                  Model(top + 1, false)};
    Model* m = intra ? u : expr.data();
    ArithDecoder a(r);
    f.expression.select1 = a.decode(m[0]);
    f.expression.intensity1 = value(a.decode(m[1]));
    f.expression.select2 = a.decode(m[2]);
    f.expression.intensity2 = value(a.decode(m[3]));
    segment_end(a, "FAP 2 segment");
    f.expression.init_face = int(get(1, "FAP 2"));
    f.expression.def = int(get(1, "FAP 2"));
  }
}

void FbaReader::Impl::read_low_level(Frame& f, bool intra) {
  if ((mask >> 2).none()) return;
  ArithDecoder a(r);
  for (int n = 3; n <= kNumFaps; ++n) {
    const size_t i = size_t(n - 1);
    if (!mask[i]) continue;
    if (intra) {
      Model u(imax[i] + imin[i] + 1, false);
      level[i] = a.decode(u) - imin[i];
    } else {
      level[i] += a.decode(pmodel[i]) - pmin[i];
    }
    f.v[i] = double(level[i]) * step[i];
  }
  segment_end(a, "FAP segment");
}

bool FbaReader::Impl::decode(Frame& f) {
  if (ended) return false;
  if (!skip_start_codes()) {
    ended = true;
    return false;
  }
  if (r.at_end()) fail("E28", r.pos(), "the stream ends without the end-of-sequence code 0x000001B1");
  read_header();
  if (plane.intra) {
    read_masks_and_ranges();
  } else if (!have_intra) {
    fail("E25", uint64_t(plane.first_bit), "a predictive plane before any intra plane");
  }
  if (plane.has_rate && frames == 0) {
    h.rate = plane.rate;
    h.rate_text = format_rate(plane.rate);
  }
  f = Frame{};
  f.mask = mask;
  number += 1 + plane.skipped;
  f.number = number;
  read_fap12(f, plane.intra);
  read_low_level(f, plane.intra);
  plane.bits = int64_t(r.pos()) - plane.first_bit;
  ++frames;
  return true;
}

FbaReader::FbaReader(std::unique_ptr<Impl> i) : impl_(std::move(i)) {}
FbaReader::FbaReader(FbaReader&&) noexcept = default;
FbaReader& FbaReader::operator=(FbaReader&&) noexcept = default;
FbaReader::~FbaReader() = default;

FbaReader FbaReader::open(const std::string& path) {
  std::unique_ptr<Impl> impl;
  if (path == "-") {
    impl = std::make_unique<Impl>(path, stdin, false);
  } else {
    std::error_code ec;
    std::FILE* f = std::filesystem::is_directory(path, ec) ? nullptr : std::fopen(path.c_str(), "rb");
    if (!f) {
      Diagnostic d;
      d.file = path;
      d.code = "E00";
      d.message = std::string("cannot open: ") + (errno ? std::strerror(errno) : "a directory");
      throw ParseError(d);
    }
    impl = std::make_unique<Impl>(path, f, true);
  }
  impl->start();
  return FbaReader(std::move(impl));
}

FbaReader FbaReader::from_memory(std::string_view bytes, std::string name) {
  auto impl = std::make_unique<Impl>(std::move(name), reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  impl->start();
  return FbaReader(std::move(impl));
}

const Header& FbaReader::header() const { return impl_->h; }
bool FbaReader::next(Frame& f) { return impl_->next(f); }
const FbaPlane& FbaReader::plane() const { return impl_->plane; }
int64_t FbaReader::frames_read() const { return impl_->frames - (impl_->peeked ? 1 : 0); }
int64_t FbaReader::bits_read() const { return int64_t(impl_->r.pos()); }
const std::string& FbaReader::file() const { return impl_->file; }

Stream read_fba(std::string_view bytes, std::string name) {
  FbaReader r = FbaReader::from_memory(bytes, std::move(name));
  Stream s;
  s.header = r.header();
  Frame f;
  while (r.next(f)) s.frames.push_back(f);
  s.header = r.header();
  return s;
}

}  // namespace fap
