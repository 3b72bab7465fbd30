// One interface over both formats: Source reads a .fap or an FBA stream, told apart by the
// first byte (an FBA stream starts with a zero byte, which no .fap file does); Sink writes
// either.
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <optional>
#include <unistd.h>

#include "fap/fap.h"

namespace fap {

bool looks_like_fba(std::string_view first_bytes) { return !first_bytes.empty() && first_bytes[0] == '\0'; }

struct Source::Impl {
  std::string piped;  // standard input from a pipe, read whole (it cannot be peeked and given back)
  std::optional<Reader> ascii;
  std::optional<FbaReader> fba;
};

Source::Source(std::unique_ptr<Impl> i) : impl_(std::move(i)) {}
Source::Source(Source&&) noexcept = default;
Source& Source::operator=(Source&&) noexcept = default;
Source::~Source() = default;

Source Source::open(const std::string& path, ReadOptions options) {
  auto impl = std::make_unique<Impl>();
  bool fba = false;
  if (path == "-") {
    // A seekable standard input (a redirected file) is peeked and rewound; a pipe is read whole.
    unsigned char c = 1;
    ssize_t got = ::read(0, &c, 1);
    if (got <= 0 || ::lseek(0, -got, SEEK_CUR) >= 0) {
      fba = got == 1 && c == 0;
    } else {
      impl->piped.assign(reinterpret_cast<const char*>(&c), size_t(got));
      char buf[1 << 16];
      ssize_t n;
      while ((n = ::read(0, buf, sizeof buf)) > 0) impl->piped.append(buf, size_t(n));
      if (looks_like_fba(impl->piped))
        impl->fba.emplace(FbaReader::from_memory(impl->piped, "-"));
      else
        impl->ascii.emplace(Reader::from_memory(impl->piped, "<stdin>", std::move(options)));
      return Source(std::move(impl));
    }
  } else if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    std::error_code ec;
    fba = !std::filesystem::is_directory(path, ec) && std::fgetc(f) == 0;
    std::fclose(f);
  }
  if (fba)
    impl->fba.emplace(FbaReader::open(path));
  else
    impl->ascii.emplace(Reader::open(path, std::move(options)));
  return Source(std::move(impl));
}

Source Source::from_memory(std::string_view data, std::string display_name, ReadOptions options) {
  auto impl = std::make_unique<Impl>();
  if (looks_like_fba(data))
    impl->fba.emplace(FbaReader::from_memory(data, std::move(display_name)));
  else
    impl->ascii.emplace(Reader::from_memory(data, std::move(display_name), std::move(options)));
  return Source(std::move(impl));
}

const Header& Source::header() const { return impl_->fba ? impl_->fba->header() : impl_->ascii->header(); }
bool Source::next(Frame& f) { return impl_->fba ? impl_->fba->next(f) : impl_->ascii->next(f); }
int64_t Source::frames_read() const { return impl_->fba ? impl_->fba->frames_read() : impl_->ascii->frames_read(); }
int64_t Source::warnings() const { return impl_->fba ? 0 : impl_->ascii->warnings(); }
const std::string& Source::file() const { return impl_->fba ? impl_->fba->file() : impl_->ascii->file(); }
FbaReader* Source::fba() { return impl_->fba ? &*impl_->fba : nullptr; }

bool is_fba_path(std::string_view path) {
  if (path.size() < 4) return false;
  std::string ext(path.substr(path.size() - 4));
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".fba";
}

Sink::Sink(std::FILE* out, bool fba, Dialect dialect, FbaOptions options) {
  if (fba)
    fba_ = std::make_unique<FbaWriter>(out, options);
  else
    ascii_ = std::make_unique<Writer>(out, dialect);
}
Sink::Sink(Sink&&) noexcept = default;
Sink::~Sink() = default;

void Sink::header(const Header& h) { fba_ ? fba_->header(h) : ascii_->header(h); }
void Sink::frame(const Frame& f) { fba_ ? fba_->frame(f) : ascii_->frame(f); }
void Sink::flush() { fba_ ? fba_->flush() : ascii_->flush(); }
Writer* Sink::ascii() { return ascii_.get(); }
FbaWriter* Sink::fba() { return fba_.get(); }

}  // namespace fap
