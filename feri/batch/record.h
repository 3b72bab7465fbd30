// What makes a batch job resumable: the hash of everything it was rendered from (the FAP
// file, the faces, the options, the output kind), recorded beside its output once the
// output is complete. A job whose output is there with the same record is done; any
// changed input, a missing or replaced output renders it again.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

namespace feri::batch {

// FNV-1a 64 over labelled parts, so that moving bytes between parts changes the hash.
class InputsHash {
 public:
  void add(std::string_view label, std::string_view bytes);
  // The file's bytes; throws std::runtime_error naming it when unreadable.
  void add_file(std::string_view label, const std::filesystem::path& path);
  std::string hex() const;  // "fnv1a64:0123456789abcdef"

 private:
  uint64_t h_ = 0xcbf29ce484222325ull;
};

// ".NAME.feri-batch" beside the output.
std::filesystem::path record_path(const std::filesystem::path& output);

// The record says `inputs` and, for a single-file output, the file is the one recorded
// (same size and modification time). Frame sequences are checked by their record alone.
bool is_done(const std::filesystem::path& output, const std::string& inputs, bool sequence);

// Written after the output is complete, through a temporary file renamed into place.
void write_record(const std::filesystem::path& output, const std::string& inputs, bool sequence);

}  // namespace feri::batch
