// FAPU from the neutral face's feature points (the standard's formulas, /1024).
#include <cmath>

#include "fap/fap.h"

namespace fap {

double Fapu::of(Unit u) const {
  switch (u) {
    case Unit::IRISD: return irisd;
    case Unit::ES: return es;
    case Unit::ENS: return ens;
    case Unit::MNS: return mns;
    case Unit::MW: return mw;
    case Unit::AU: return au;
    case Unit::None: break;
  }
  return 0;
}

Fapu compute_fapu(const FeaturePoints& fp) {
  auto at = [&](const char* id) -> const Vec3& {
    auto it = fp.find(id);
    if (it == fp.end()) throw std::invalid_argument(std::string("FAPU: feature point ") + id + " is missing");
    return it->second;
  };
  auto positive = [](const char* name, double d) {
    if (!(d > 0) || !std::isfinite(d))
      throw std::invalid_argument(std::string("FAPU: ") + name + " is not positive (" + std::to_string(d) +
                                  "); are the feature points in the face frame (y up, x to the face's left)?");
    return d / 1024.0;
  };
  Fapu u;
  u.irisd = positive("IRISD0 = 3.1.y - 3.3.y", at("3.1").y - at("3.3").y);
  u.es = positive("ES0 = 3.5.x - 3.6.x", at("3.5").x - at("3.6").x);
  u.ens = positive("ENS0 = 3.5.y - 9.15.y", at("3.5").y - at("9.15").y);
  u.mns = positive("MNS0 = 9.15.y - 2.2.y", at("9.15").y - at("2.2").y);
  u.mw = positive("MW0 = 8.3.x - 8.4.x", at("8.3").x - at("8.4").x);
  return u;
}

}  // namespace fap
