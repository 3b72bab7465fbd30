// --shard I/N: the rows I, I+N, I+2N, ... of a manifest (I from 0), so that N processes
// (a Slurm array, a Kubernetes Indexed Job) split it without talking to each other.
#pragma once

#include <string>
#include <string_view>

namespace feri::batch {

struct Shard {
  int index = 0, count = 1;
  bool contains(int row) const { return row % count == index; }
  std::string name() const { return std::to_string(index) + "/" + std::to_string(count); }
};

// "I/N" with 0 <= I < N; throws std::invalid_argument saying what was expected.
Shard parse_shard(std::string_view text);

}  // namespace feri::batch
