#include "feri/batch/shard.h"

#include <charconv>
#include <stdexcept>

namespace feri::batch {

Shard parse_shard(std::string_view text) {
  Shard s;
  const size_t slash = text.find('/');
  auto number = [](std::string_view t, int& out) {
    const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), out);
    return !t.empty() && ec == std::errc() && end == t.data() + t.size();
  };
  if (slash == std::string_view::npos || !number(text.substr(0, slash), s.index) ||
      !number(text.substr(slash + 1), s.count) || s.count < 1 || s.index < 0 || s.index >= s.count)
    throw std::invalid_argument("--shard: expected I/N with 0 <= I < N (such as 0/4), found '" + std::string(text) + "'");
  return s;
}

}  // namespace feri::batch
