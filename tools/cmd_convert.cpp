// feri convert: dialects, masked-FAP policies and frame-rate conversion, streaming.
#include <cstdio>
#include <optional>

#include "tools/atomic_output.h"
#include "tools/commands.h"
#include "tools/fap_input.h"

namespace feri::tools {
namespace {

// What the output format could not hold, as the writer counted it.
void warn_about_losses(fap::Sink& w, fap::Dialect dialect, fap::Rational rate) {
  if (const fap::FbaWriter* b = w.fba()) {
    if (b->report().clamped_fap12)
      std::fprintf(stderr, "feri: warning: %lld FAP 1/2 fields outside their ranges clamped for FBA\n",
                   static_cast<long long>(b->report().clamped_fap12));
    if (b->report().rate_approximated)
      std::fprintf(stderr, "feri: warning: the rate %s has no exact FBA code: the nearest 1/16 fps is written\n",
                   fap::format_rate(rate).c_str());
  }
  const fap::Writer* a = w.ascii();
  if (a && a->header_name_changed())
    std::fprintf(stderr, "feri: note: header name written as one token for the xface dialect (blanks became '_')\n");
  if (a && dialect == fap::Dialect::Xface && rate.den != 1)
    std::fprintf(stderr, "feri: warning: Xface reads the frame rate as a whole number: %g fps plays at %lld\n",
                 rate.value(), static_cast<long long>(rate.value()));
  if (a && a->rounded_values())
    std::fprintf(stderr, "feri: warning: %lld decimal values rounded to integers for the %s dialect\n",
                 static_cast<long long>(a->rounded_values()), fap::dialect_name(dialect));
  if (a && a->dropped_fap12())
    std::fprintf(stderr, "feri: warning: FAP 1/2 (viseme/expression) dropped from %lld frames: GRETA files cannot hold them\n",
                 static_cast<long long>(a->dropped_fap12()));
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
    std::optional<fap::Resampler> resampler;
    if (resample) {
      resampler.emplace(h.rate, out_rate, in_frames);
      h.rate = out_rate;
      h.declared = resampler->output_frames();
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
    while (r.next(f)) {
      if (!resolve) {
        w.frame(f);
        continue;
      }
      fap::Frame g = resolver.resolve(f);
      g.mask = resolver.known();
      if (!resampler) {
        w.frame(g);
        continue;
      }
      for (const fap::Frame& out_frame : resampler->push(g)) w.frame(out_frame);
    }
    if (resampler)
      for (const fap::Frame& out_frame : resampler->finish()) w.frame(out_frame);
    w.flush();
    warn_about_losses(w, dialect, h.rate);
    out.commit();
    return 0;
  };
}

}  // namespace feri::tools
