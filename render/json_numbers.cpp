#include "render/json_numbers.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <vector>

namespace feri::render {

std::optional<double> json_float_out_of_range(const nlohmann::json& j) {
  std::vector<const nlohmann::json*> todo{&j};
  while (!todo.empty()) {
    const nlohmann::json& v = *todo.back();
    todo.pop_back();
    if (v.is_number_float()) {
      const double x = v.get<double>();
      if (!std::isfinite(x) || std::fabs(x) > kMaxJsonFloat) return x;
    } else if (v.is_structured()) {
      for (const nlohmann::json& e : v) todo.push_back(&e);
    }
  }
  return std::nullopt;
}

std::string number_out_of_range(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "number out of range (%g)", x);
  return buf;
}

}  // namespace feri::render
