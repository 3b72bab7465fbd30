// The FAP library through pkg-config and the compiler alone.
#include <cstdio>

#include "fap/fap.h"

int main() {
  const fap::Rational r = fap::parse_rate("25");
  std::printf("%lld/%lld\n", static_cast<long long>(r.num), static_cast<long long>(r.den));
}
