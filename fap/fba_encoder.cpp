// The FBA encoder: frames to face object planes (spec/fba-format.md). Frames wait in a
// bounded lookahead so that each intra plane can send the tightest ranges its run of
// predictive planes needs; predictive planes code the difference to the value the decoder
// reconstructs, so they never drift.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "fap/fba_internal.h"

namespace fap {
using namespace fba;

namespace {

// Range codes per FAP (3..68 at [n-1]) and the level ranges they give.
struct Ranges {
  std::array<int, kNumFaps> code_imax{}, code_imin{}, code_pmax{}, code_pmin{};
  std::array<int, kNumFaps> imax{}, imin{}, pmax{}, pmin{};
};

int smallest_code(int64_t levels, int fap_quant) {
  for (int c = 0; c < 32; ++c)
    if (range_levels(c, fap_quant) >= levels) return c;
  return -1;
}

std::string at_frame(int64_t frame, int fap) {
  return "frame " + std::to_string(frame) + ", FAP " + std::to_string(fap) + " (" + fap_info(fap).name + ")";
}

}  // namespace

struct FbaWriter::Impl {
  BitWriter w;
  FbaOptions o;
  FbaEncodeReport rep;
  Header h;
  bool done = false;
  std::vector<Frame> pending;  // numbered in the bitstream's count, from 0
  int64_t next_number = 0, last_in = 0;
  bool any_input = false;

  // The current run of planes, as the decoder will see it.
  bool have_intra = false;
  std::bitset<kNumFaps> mask;
  int64_t since_intra = 0;
  Ranges r;
  std::array<double, kNumFaps> recon{};
  std::array<int64_t, kNumFaps> diff{};  // the changes fits() found, coded next
  std::array<int, kNumFaps> step{};      // each FAP's quantiser step (a table look-up once)
  std::array<Model, kNumFaps> pmodel;
  std::array<Model, 3> vis;  // predictive FAP 1 models: select1, select2, blend
  std::array<Model, 4> expr; // predictive FAP 2 models
  int64_t prev_number = -1;

  Impl(std::FILE* out, FbaOptions opt) : w(out), o(opt) {
    if (o.fap_quant < 0 || o.fap_quant > 31) throw std::invalid_argument("fap_quant must be 0..31");
    if (o.intra_every < 0) throw std::invalid_argument("intra_every must be 0 or more");
    if (o.partial_mask_type != 1 && o.partial_mask_type != 2) throw std::invalid_argument("partial_mask_type must be 1 or 2");
    if (o.lookahead < 1) o.lookahead = 1;
    w.put(kFaceObjectStart, 32);
    for (int n = 3; n <= kNumFaps; ++n) step[size_t(n - 1)] = step_of(n, o.fap_quant);
  }

  void check_values(const Frame& f) const {
    for (int n = 3; n <= kNumFaps; ++n)
      if (f.has(n) && !(std::fabs(f.value(n)) <= 1e9))
        throw std::invalid_argument(at_frame(f.number, n) + ": the value " + format_g(f.value(n)) + " is beyond the largest FBA range");
  }

  void choose_ranges(size_t from, size_t to);
  bool fits(const Frame& f);
  void encode_pending();
  void put_skip(int64_t skip);
  void put_intra_header(const Frame& f);
  void put_fap12(const Frame& f, bool intra);
  void put_low_level(const Frame& f, bool intra);
  void plane(const Frame& f, bool intra);
};

// The tightest codes that hold the levels of frames [from, to): the first is the intra plane.
void FbaWriter::Impl::choose_ranges(size_t from, size_t to) {
  const int q = o.fap_quant;
  const Frame& first = pending[from];
  for (int n = 3; n <= kNumFaps; ++n) {
    if (!first.has(n)) continue;
    const int step = step_of(n, q);
    int64_t level = quantise(first.value(n), step), dmax = 0, dmin = 0;
    double rec = double(level) * step;
    for (size_t k = from + 1; k < to; ++k) {
      int64_t d = quantise(pending[k].value(n) - rec, step);
      rec += double(d) * step;
      dmax = std::max(dmax, d);
      dmin = std::min(dmin, d);
    }
    const FapInfo& fi = fap_info(n);
    const size_t i = size_t(n - 1);
    if (o.new_ranges) {
      int c[4] = {smallest_code(std::max<int64_t>(level, 0), q), smallest_code(std::max<int64_t>(-level, 0), q),
                  smallest_code(dmax, q), smallest_code(-dmin, q)};
      for (int j = 0; j < 4; ++j)
        if (c[j] < 0)
          throw std::invalid_argument(at_frame(first.number, n) + ": " + (j < 2 ? "the value" : "a change") +
                                      " needs more than the largest FBA range at fap_quant " + std::to_string(q) +
                                      (q == 0 ? " (±1860); use --fap-quant 1 or more" : ""));
      r.code_imax[i] = c[0], r.code_imin[i] = c[1], r.code_pmax[i] = c[2], r.code_pmin[i] = c[3];
      r.imax[i] = range_levels(c[0], q), r.imin[i] = range_levels(c[1], q);
      r.pmax[i] = range_levels(c[2], q), r.pmin[i] = range_levels(c[3], q);
    } else {
      r.imax[i] = r.imin[i] = default_levels(fi.intra_max, q);
      r.pmax[i] = r.pmin[i] = default_levels(fi.inter_max, q);
      if (std::abs(level) > r.imax[i] || dmax > r.pmax[i] || -dmin > r.pmin[i])
        throw std::invalid_argument(at_frame(first.number, n) + ": beyond the default FBA range at fap_quant " +
                                    std::to_string(q));
    }
  }
}

bool FbaWriter::Impl::fits(const Frame& f) {
  for (int n = 3; n <= kNumFaps; ++n) {
    if (!f.has(n)) continue;
    const size_t i = size_t(n - 1);
    const int64_t d = diff[i] = quantise(f.value(n) - recon[i], step[i]);
    if (d > r.pmax[i] || -d > r.pmin[i]) return false;
  }
  return true;
}

void FbaWriter::Impl::encode_pending() {
  for (size_t i = 0; i < pending.size(); ++i) {
    const Frame& f = pending[i];
    const bool forced = !have_intra || f.mask != mask || (o.intra_every > 0 && since_intra >= o.intra_every);
    if (!forced && fits(f)) {  // leaves the changes in diff
      plane(f, false);
      continue;
    }
    size_t end = i + 1;
    while (end < pending.size() && pending[end].mask == f.mask &&
           (o.intra_every == 0 || int64_t(end - i) < o.intra_every))
      ++end;
    choose_ranges(i, end);
    plane(f, true);
  }
  pending.clear();
}

void FbaWriter::Impl::put_skip(int64_t skip) {
  w.put_bit(skip > 0);
  if (skip <= 0) return;
  for (; skip >= 15; skip -= 15) w.put(15, 4);
  w.put(uint32_t(skip), 4);
}

void FbaWriter::Impl::put_intra_header(const Frame& f) {
  w.put_bit(o.frame_rate);
  if (o.frame_rate) {
    RateCode c = rate_code(h.rate);
    rep.rate_approximated = rep.rate_approximated || !c.exact;
    w.put(uint32_t(c.frame_rate), 8);
    w.put(uint32_t(c.seconds), 4);
    w.put_bit(c.offset);
  }
  w.put_bit(o.time_code);
  if (o.time_code) {
    // The time of the frame, whole seconds; hours wrap at 32 (5 bits).
    const int64_t t = h.rate.num > 0 ? int64_t(std::floor(double(f.number) * double(h.rate.den) / double(h.rate.num))) : 0;
    w.put(uint32_t((t / 3600) % 32), 5);
    w.put(uint32_t((t / 60) % 60), 6);
    w.put_bit(1);
    w.put(uint32_t(t % 60), 6);
  }
}

void FbaWriter::Impl::put_fap12(const Frame& f, bool intra) {
  const int q = o.fap_quant, top = intensity_levels(q);
  auto clamp = [&](int v, int hi) {
    if (v >= 0 && v <= hi) return v;
    ++rep.clamped_fap12;
    return std::clamp(v, 0, hi);
  };
  auto level = [&](int v) { return std::min(top, int(quantise(clamp(v, 63), q == 0 ? 1 : q))); };
  if (f.has(kViseme)) {
    Model u[3] = {Model(kNumVisemes, false), Model(kNumVisemes, false), Model(top + 1, false)};
    Model* m = intra ? u : vis.data();
    ArithEncoder a(w);
    a.encode(m[0], clamp(f.viseme.select1, kNumVisemes - 1));
    a.encode(m[1], clamp(f.viseme.select2, kNumVisemes - 1));
    a.encode(m[2], level(f.viseme.blend));
    a.flush();
    rep.stuffing_bits += a.stuffed();
    w.put_bit(clamp(f.viseme.def, 1));
  }
  if (f.has(kExpression)) {
    Model u[4] = {Model(kNumExpressions, false), Model(top + 1, false), Model(kNumExpressions, false), Model(top + 1, false)};
    Model* m = intra ? u : expr.data();
    const Expression& x = f.expression;
    ArithEncoder a(w);
    a.encode(m[0], clamp(x.select1, kNumExpressions - 1));
    a.encode(m[1], level(x.intensity1));
    a.encode(m[2], clamp(x.select2, kNumExpressions - 1));
    a.encode(m[3], level(x.intensity2));
    a.flush();
    rep.stuffing_bits += a.stuffed();
    w.put_bit(clamp(x.init_face, 1));
    w.put_bit(clamp(x.def, 1));
  }
}

void FbaWriter::Impl::put_low_level(const Frame& f, bool intra) {
  if ((f.mask >> 2).none()) return;
  ArithEncoder a(w);
  for (int n = 3; n <= kNumFaps; ++n) {
    if (!f.has(n)) continue;
    const size_t i = size_t(n - 1);
    if (intra) {
      int64_t level = quantise(f.value(n), step[i]);
      Model u(r.imax[i] + r.imin[i] + 1, false);
      a.encode(u, int(level + r.imin[i]));
      recon[i] = double(level) * step[i];
    } else {
      const int64_t d = diff[i];  // fits() has just found it
      a.encode(pmodel[i], int(d + r.pmin[i]));
      recon[i] += double(d) * step[i];
    }
  }
  a.flush();
  rep.stuffing_bits += a.stuffed();
}

void FbaWriter::Impl::plane(const Frame& f, bool intra) {
  w.put_bit(intra);
  w.put(1, 2);  // face_paramset_mask: FAPs
  if (intra) put_intra_header(f);
  put_skip(f.number - prev_number - 1);
  prev_number = f.number;
  if (intra) {
    const int q = o.fap_quant;
    w.put(uint32_t(q), 5);
    for (int g = 0; g < kGroups; ++g) {
      w.put_bit(1);
      int count = 0;
      for (int j = 0; j < kGroupSize[size_t(g)]; ++j) count += f.has(kGroupFirst[size_t(g)] + j);
      const int type = count == 0 ? 0 : count == kGroupSize[size_t(g)] ? 3 : o.partial_mask_type;
      w.put(uint32_t(type), 2);
      if (type == 1 || type == 2)
        for (int j = 0; j < kGroupSize[size_t(g)]; ++j) w.put_bit(f.has(kGroupFirst[size_t(g)] + j));
    }
    w.put_bit(0);  // suggested_gender
    w.put_bit(0);  // coding_type: predictive
    for (int k = 0; k < 4; ++k) w.put_bit(o.new_ranges);
    const std::array<int, kNumFaps>* codes[4] = {&r.code_imax, &r.code_imin, &r.code_pmax, &r.code_pmin};
    for (int k = 0; o.new_ranges && k < 4; ++k)
      for (int g = 1; g < kGroups; ++g)
        for (int j = 0; j < kGroupSize[size_t(g)]; ++j) {
          const int n = kGroupFirst[size_t(g)] + j;
          if (j % 4 == 0) w.put_bit(1);
          if (f.has(n)) w.put(uint32_t((*codes[k])[size_t(n - 1)]), 5);
        }
    // The run's predictive models start afresh.
    for (int n = 3; n <= kNumFaps; ++n)
      if (f.has(n)) pmodel[size_t(n - 1)] = Model(r.pmax[size_t(n - 1)] + r.pmin[size_t(n - 1)] + 1, true);
    const int top = intensity_levels(q);
    vis = {Model(kNumVisemes, true), Model(kNumVisemes, true), Model(top + 1, true)};
    expr = {Model(kNumExpressions, true), Model(top + 1, true), Model(kNumExpressions, true), Model(top + 1, true)};
    have_intra = true;
    mask = f.mask;
    since_intra = 0;
  }
  put_fap12(f, intra);
  put_low_level(f, intra);
  ++since_intra;
  ++rep.frames;
  ++(intra ? rep.intra_planes : rep.predictive_planes);
  w.drain();
}

FbaWriter::FbaWriter(std::FILE* out, FbaOptions options) : impl_(std::make_unique<Impl>(out, options)) {}
FbaWriter::~FbaWriter() = default;

void FbaWriter::header(const Header& h) {
  rate_code(h.rate);  // refuses a rate without a code before any frame
  impl_->h = h;
}

void FbaWriter::frame(const Frame& in) {
  Impl& m = *impl_;
  if (m.done) throw std::logic_error("FbaWriter: frame after flush");
  m.check_values(in);
  Frame f = in;
  // The first frame's number and the gaps between increasing numbers are kept as
  // skip_frames, so that a decoded stream encodes again to the same frame numbers.
  int64_t skip = !m.any_input ? std::max<int64_t>(in.number, 0)
                 : in.number > m.last_in + 1 ? in.number - m.last_in - 1
                                             : 0;
  if (skip > kSkipLimit) throw std::invalid_argument("frame " + std::to_string(in.number) + ": a gap of more than 2^30 frames");
  f.number = m.next_number + skip;
  m.next_number = f.number + 1;
  m.last_in = in.number;
  m.any_input = true;
  m.pending.push_back(f);
  if (int64_t(m.pending.size()) >= m.o.lookahead) m.encode_pending();
}

void FbaWriter::flush() {
  Impl& m = *impl_;
  if (m.done) return;
  m.encode_pending();
  m.w.stuff_to_byte();
  m.w.put(kSequenceEnd, 32);
  m.rep.bits = m.w.bits();
  m.done = true;
  m.w.drain();
}

const FbaEncodeReport& FbaWriter::report() const { return impl_->rep; }
std::string& FbaWriter::bytes() { return impl_->w.bytes(); }

std::string write_fba(const Stream& s, FbaOptions options) {
  FbaWriter w(nullptr, options);
  w.header(s.header);
  for (const Frame& f : s.frames) w.frame(f);
  w.flush();
  return std::move(w.bytes());
}

}  // namespace fap
