// The FAP encoder: displacement = value x unit along the FAP's direction, inverted.
#include <cmath>

#include "fap/fap.h"

namespace fap {
namespace {

double component(const Vec3& v, Axis a) {
  switch (a) {
    case Axis::X: return v.x;
    case Axis::Y: return v.y;
    case Axis::Z: return v.z;
    case Axis::None: break;
  }
  return 0;
}

}  // namespace

Vec3 displacement(int fap, double value, const Fapu& fapu) {
  const FapInfo& f = fap_info(fap);
  double d = value * fapu.of(f.unit) * f.sign;
  Vec3 r;
  if (f.axis == Axis::X) r.x = d;
  if (f.axis == Axis::Y) r.y = d;
  if (f.axis == Axis::Z) r.z = d;
  return r;
}

Frame encode_displacements(const FeaturePoints& neutral, const FeaturePoints& current, const Fapu& fapu,
                           EncodeOptions options) {
  Frame out;
  for (const FapInfo& f : fap_table()) {
    if (f.axis == Axis::None || !*f.feature_point) continue;
    auto n = neutral.find(f.feature_point);
    auto c = current.find(f.feature_point);
    if (n == neutral.end() || c == current.end()) continue;
    double unit = fapu.of(f.unit);
    if (!(unit > 0)) continue;
    Vec3 d{c->second.x - n->second.x, c->second.y - n->second.y, c->second.z - n->second.z};
    double v = component(d, f.axis) * f.sign / unit;
    if (!f.bidirectional && v < 0) v = 0;
    if (options.round) v = std::round(v) + 0.0;  // + 0.0 turns -0 into 0
    out.set(f.number, v);
  }
  return out;
}

double encode_rotation(int fap, double radians, EncodeOptions options) {
  const FapInfo& f = fap_info(fap);
  if (f.unit != Unit::AU) throw std::invalid_argument(std::string("FAP ") + f.name + " is not a rotation");
  double v = radians / Fapu::au;
  if (!f.bidirectional && v < 0) v = 0;
  return options.round ? std::round(v) + 0.0 : v;
}

}  // namespace fap
