// The one-euro filter (Casiez, Roussel, Vogel, CHI 2012): an adaptive low-pass filter whose
// cutoff rises with the signal's speed, so slow jitter is smoothed away while fast motion
// passes with little lag. Causal: each output depends only on past and present samples.
#pragma once

namespace feri {

struct OneEuroParams {
  double min_cutoff = 1.0;  // Hz: the cutoff when the signal is still (less jitter: lower)
  double beta = 0.0;        // cutoff increase per unit of speed (units/s) (less lag: higher)
  double d_cutoff = 1.0;    // Hz: cutoff of the speed estimate
};

class OneEuroFilter {
 public:
  explicit OneEuroFilter(OneEuroParams p = {}) : p_(p) {}
  // Filters sample x taken dt seconds after the previous one (dt > 0). The first sample
  // (and the first after reset()) passes unchanged.
  double operator()(double x, double dt);
  void reset() { started_ = false; }
  bool started() const { return started_; }
  double value() const { return x_; }
  const OneEuroParams& params() const { return p_; }

  // The smoothing factor of a first-order low-pass filter with this cutoff at this step.
  static double alpha(double cutoff_hz, double dt);

 private:
  OneEuroParams p_;
  bool started_ = false;
  double x_ = 0, dx_ = 0;
};

}  // namespace feri
