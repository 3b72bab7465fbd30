#include "feri/track/one_euro.h"

#include <cmath>
#include <numbers>

namespace feri {

double OneEuroFilter::alpha(double cutoff_hz, double dt) {
  const double tau = 1.0 / (2 * std::numbers::pi * cutoff_hz);
  return 1.0 / (1.0 + tau / dt);
}

double OneEuroFilter::operator()(double x, double dt) {
  if (!started_ || !(dt > 0)) {
    if (!started_) dx_ = 0;
    started_ = true;
    x_ = x;
    return x_;
  }
  const double dx = (x - x_) / dt;
  dx_ += alpha(p_.d_cutoff, dt) * (dx - dx_);
  const double cutoff = p_.min_cutoff + p_.beta * std::abs(dx_);
  x_ += alpha(cutoff, dt) * (x - x_);
  return x_;
}

}  // namespace feri
