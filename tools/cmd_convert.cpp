// feri convert: dialects, masked-FAP policies and frame-rate conversion, streaming.
#include <cmath>
#include <cstdio>

#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/fap_input.h"

namespace feri::tools {
namespace {

// Linear interpolation between resolved frames a and b (t in [0,1]); FAP 1/2 are categorical
// and come from the nearer frame.
fap::Frame blend(const fap::Frame& a, const fap::Frame& b, double t) {
  fap::Frame o = t < 0.5 ? a : b;
  o.mask = a.mask | b.mask;
  for (int i = 2; i < fap::kNumFaps; ++i) o.v[size_t(i)] = a.v[size_t(i)] * (1 - t) + b.v[size_t(i)] * t;
  return o;
}

}  // namespace

Action setup_convert(CLI::App& app) {
  struct Opts {
    std::string in, out, dialect = "canonical", policy, fps;
    bool strict = false;
    int fap_quant = 1, intra_every = 0;
  };
  auto o = std::make_shared<Opts>();
  app.add_option("input", o->in, "FAP file ('-' reads standard input)")->required();
  app.add_option("-o,--output", o->out, "Output FAP file ('-' writes standard output); a name ending in .fba writes the FBA bitstream")->required();
  app.add_option("--dialect", o->dialect, choice_help(fap::dialect_table()))
      ->check(CLI::IsMember(choice_names(fap::dialect_table())));
  app.add_option("--policy", o->policy,
                 "Fill masked-out FAPs: " + choice_help(fap::policy_table()) + "; default: keep the masks as they are")
      ->check(CLI::IsMember(choice_names(fap::policy_table())));
  app.add_option("--fps", o->fps, "Resample to this frame rate (25, 29.97, 30000/1001), interpolating between frames");
  app.add_flag("--strict", o->strict, "Treat every tolerated deviation as an error");
  app.add_option("--fap-quant", o->fap_quant, "FBA output: the quantiser, 0 (lossless) to 31 (default 1)")->check(CLI::Range(0, 31));
  app.add_option("--intra-every", o->intra_every, "FBA output: an intra plane at least every N frames (default 0: at the start and on mask changes)")
      ->check(CLI::NonNegativeNumber);
  return [o] {
    fap::Dialect dialect = fap::parse_dialect(o->dialect);
    bool resample = !o->fps.empty();
    fap::Rational out_rate{};
    if (resample) {
      try {
        out_rate = fap::parse_rate(o->fps);
      } catch (const std::invalid_argument& e) {
        throw Failure(std::string("--fps: ") + e.what(), 2);
      }
    }
    // Resampling fills every FAP; without a policy it holds (the MPEG-4 decoder model).
    bool resolve = !o->policy.empty() || resample;
    fap::Policy policy = o->policy.empty() ? fap::Policy::Hold : fap::parse_policy(o->policy);

    // The output header needs the frame count: count the input first when it is a file
    // (a fast pass), otherwise trust the header's count.
    int64_t in_frames = -1;
    if (o->in != "-") {
      fap::ReadOptions quiet;
      quiet.strict = o->strict;
      quiet.on_warning = [](const fap::Diagnostic&) {};
      fap::Source counter = fap::Source::open(o->in, quiet);
      fap::Frame f;
      while (counter.next(f)) {
      }
      in_frames = counter.frames_read();
    }
    fap::Source r = open_fap(o->in, o->strict);
    fap::Header h = r.header();
    if (in_frames < 0) in_frames = h.declared;
    fap::Rational in_rate = h.rate;
    if (resample) {
      h.rate = out_rate;
      // Output frame k sits at time k / out_rate; the last one not after the last input frame.
      h.declared = in_frames > 0 ? int64_t(std::floor((in_frames - 1) * out_rate.value() / in_rate.value() + 1e-9)) + 1 : 0;
    } else {
      h.declared = in_frames;
    }

    AtomicOutput out(o->out);
    fap::FbaOptions fba;
    fba.fap_quant = o->fap_quant;
    fba.intra_every = o->intra_every;
    fap::Sink w = fap_writer(o->out, out.file(), dialect, fba);
    w.header(h);
    fap::Resolver resolver(policy);
    fap::Frame f;
    if (!resample) {
      while (r.next(f)) {
        if (resolve) {
          fap::Frame g = resolver.resolve(f);
          g.mask = resolver.known();
          w.frame(g);
        } else {
          w.frame(f);
        }
      }
    } else {
      // Two resolved input frames at a time: prev (index i - 1) and cur (index i).
      fap::Frame prev, cur;
      int64_t i = -1;
      auto advance = [&]() {
        if (!r.next(f)) return false;
        prev = cur;
        cur = resolver.resolve(f);
        cur.mask = resolver.known();
        ++i;
        return true;
      };
      if (advance()) {
        for (int64_t k = 0; k < h.declared; ++k) {
          double pos = double(k) * in_rate.value() / out_rate.value();  // in input frames
          while (double(i) < pos && advance()) {
          }
          w.frame(double(i) <= pos || i == 0 ? cur : blend(prev, cur, pos - double(i - 1)));
        }
      }
      while (r.next(f)) {
      }
    }
    w.flush();
    if (const fap::FbaWriter* b = w.fba()) {
      if (b->report().clamped_fap12)
        std::fprintf(stderr, "feri: warning: %lld FAP 1/2 fields outside their ranges clamped for FBA\n",
                     static_cast<long long>(b->report().clamped_fap12));
      if (b->report().rate_approximated)
        std::fprintf(stderr, "feri: warning: the rate %s has no exact FBA code: the nearest 1/16 fps is written\n",
                     fap::format_rate(h.rate).c_str());
    }
    const fap::Writer* a = w.ascii();
    if (a && a->header_name_changed())
      std::fprintf(stderr, "feri: note: header name written as one token for the xface dialect (blanks became '_')\n");
    if (a && dialect == fap::Dialect::Xface && h.rate.den != 1)
      std::fprintf(stderr, "feri: warning: Xface reads the frame rate as a whole number: %g fps plays at %lld\n",
                   h.rate.value(), static_cast<long long>(h.rate.value()));
    if (a && a->rounded_values())
      std::fprintf(stderr, "feri: warning: %lld decimal values rounded to integers for the %s dialect\n",
                   static_cast<long long>(a->rounded_values()), fap::dialect_name(dialect));
    if (a && a->dropped_fap12())
      std::fprintf(stderr, "feri: warning: FAP 1/2 (viseme/expression) dropped from %lld frames: GRETA files cannot hold them\n",
                   static_cast<long long>(a->dropped_fap12()));
    out.commit();
    return 0;
  };
}

}  // namespace feri::tools
