#include "feri/batch/record.h"

#include <unistd.h>

#include <cinttypes>
#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "render/fnv1a.h"

namespace feri::batch {
namespace fs = std::filesystem;
using json = nlohmann::json;

void InputsHash::add(std::string_view label, std::string_view bytes) {
  const uint64_t size = bytes.size();
  h_ = render::fnv1a64(label, h_);
  h_ = render::fnv1a64(std::string_view(reinterpret_cast<const char*>(&size), sizeof size), h_);
  h_ = render::fnv1a64(bytes, h_);
}

void InputsHash::add_file(std::string_view label, const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot read the file");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  add(label, bytes.str());
}

std::string InputsHash::hex() const {
  char s[40];
  std::snprintf(s, sizeof s, "fnv1a64:%016" PRIx64, h_);
  return s;
}

fs::path record_path(const fs::path& output) {
  return output.parent_path() / std::string(".").append(output.filename().string()).append(".feri-batch");
}

namespace {

// The output's identity: size and modification time (nanoseconds).
json stamp(const fs::path& output) {
  std::error_code ec;
  const auto size = fs::file_size(output, ec);
  if (ec) return nullptr;
  const auto time = fs::last_write_time(output, ec);
  if (ec) return nullptr;
  return {{"size", size}, {"mtime", int64_t(time.time_since_epoch().count())}};
}

}  // namespace

bool is_done(const fs::path& output, const std::string& inputs, bool sequence) {
  std::ifstream in(record_path(output));
  if (!in) return false;
  const json r = json::parse(in, nullptr, false);
  if (!r.is_object() || r.value("inputs", "") != inputs) return false;
  if (sequence) return true;
  const json now = stamp(output);
  return !now.is_null() && r.contains("output") && r["output"] == now;
}

void write_record(const fs::path& output, const std::string& inputs, bool sequence) {
  json r = {{"inputs", inputs}};
  if (!sequence) r["output"] = stamp(output);
  const fs::path path = record_path(output);
  // Unique per process and thread: shards and workers never share a temporary file.
  fs::path tmp = path;
  tmp += std::string(".").append(std::to_string(getpid())).append("-").append(
      std::to_string(std::hash<std::thread::id>()(std::this_thread::get_id())));
  {
    std::ofstream out(tmp, std::ios::binary);
    out << r.dump() << "\n";
    if (!out.flush()) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(path.string() + ": cannot write the batch record");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path.string() + ": cannot write the batch record: " + ec.message());
  }
}

}  // namespace feri::batch
