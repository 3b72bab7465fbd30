// fap: MPEG-4 Facial Animation Parameters. The FAP table, FAPU, frames and streams, the
// ASCII .fap reader and writer, the masked-FAP policies and the FAP encoder.
// Standard C++ only. The formats and rules are documented in spec/fap-format.md.
#pragma once

#include <array>
#include <bitset>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace fap {

// ---------------------------------------------------------------------------------------
// The FAP table (generated from spec/faps.tsv)

constexpr int kNumFaps = 68;  // FAP numbers run 1..68; 1 and 2 are viseme and expression
constexpr int kViseme = 1;
constexpr int kExpression = 2;

enum class Unit : uint8_t { None, IRISD, ES, ENS, MNS, MW, AU };
enum class Axis : uint8_t { None, X, Y, Z };  // the face's own frame: x to the face's left, y up, z forward

struct FapInfo {
  int number;
  const char* name;
  int group;               // 1..10
  Unit unit;
  const char* direction;   // positive direction as the standard names it ("up", "left", ...)
  Axis axis;               // axis of that direction for displacement FAPs, None otherwise
  int sign;                // +1 or -1 along axis
  bool bidirectional;
  const char* feature_point;  // "2.1", "" when none
  int quant_step;          // QP of the bitstream coder
  int intra_max, inter_max;
  int mirror;              // left/right partner, 0 when none
  int counterpart;         // inner/outer lip counterpart, 0 when none
};

std::span<const FapInfo, kNumFaps> fap_table();
const FapInfo& fap_info(int number);  // throws std::out_of_range outside 1..68
int find_fap(std::string_view name_or_number);  // 0 when unknown
const char* unit_name(Unit u);  // "MNS", ...

// The FAP groups (spec/fap-groups.tsv), their FAPs read from the table's group column.
constexpr int kNumGroups = 10;
constexpr int kJawGroup = 2, kEyesGroup = 3, kEyebrowsGroup = 4, kTongueGroup = 6, kHeadGroup = 7, kEarsGroup = 10;
struct FapGroup {
  int number;               // 1..10, as FapInfo::group
  const char* name;         // "head"
  const char* description;  // "head rotation"
  int first, last;          // its FAPs (consecutive): head 48..50
  bool has(int fap) const { return fap >= first && fap <= last; }
};
std::span<const FapGroup, kNumGroups> fap_groups();
const FapGroup& fap_group(int number);  // throws std::out_of_range outside 1..10

// Viseme and expression names (spec/visemes-expressions.md).
constexpr int kNumVisemes = 15;
constexpr int kNumExpressions = 7;
const char* viseme_name(int v);      // "none", "p_b_m", ...; "" when out of range
const char* expression_name(int e);  // "neutral", "joy", ...

// The feature points a FAP moves: its own (weight 1) first, then those spec/fap-influence.tsv
// adds (the jaw carries the lower lip). Empty for FAPs without a feature point.
struct Influence {
  const char* feature_point;
  double weight;
};
std::span<const Influence> fap_influences(int number);

// ---------------------------------------------------------------------------------------
// Feature points and FAPU

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
// MPEG-4 feature points by id ("3.5" -> position), in the face's own frame (y up).
using FeaturePoints = std::map<std::string, Vec3, std::less<>>;

// The MPEG-4 feature point ids this project knows (groups 2..11; spec/feature-points.tsv).
struct FeaturePointInfo {
  const char* id;
  const char* description;
};
std::span<const FeaturePointInfo> feature_point_table();

// Facial Animation Parameter Units: the neutral-face distances divided by 1024.
struct Fapu {
  double irisd = 0, es = 0, ens = 0, mns = 0, mw = 0;
  static constexpr double au = 1e-5;  // radians
  double of(Unit u) const;  // 0 for Unit::None
};
// Throws std::invalid_argument naming the missing point or the non-positive distance.
Fapu compute_fapu(const FeaturePoints& neutral);

// ---------------------------------------------------------------------------------------
// Frames and streams

struct Viseme {
  int select1 = 0, select2 = 0, blend = 0, def = 0;
  bool operator==(const Viseme&) const = default;
};
struct Expression {
  int select1 = 0, intensity1 = 0, select2 = 0, intensity2 = 0, init_face = 0, def = 0;
  bool operator==(const Expression&) const = default;
};

struct Frame {
  int64_t number = 0;              // as written in the file
  std::bitset<kNumFaps> mask;      // bit n-1 is FAP n: transmitted in this frame
  std::array<double, kNumFaps> v{};  // v[n-1] is FAP n's value; v[0], v[1] unused
  Viseme viseme;
  Expression expression;

  bool has(int fap) const { return mask[fap - 1]; }
  double value(int fap) const { return v[fap - 1]; }
  void set(int fap, double value) { mask.set(fap - 1); v[fap - 1] = value; }
  bool operator==(const Frame&) const = default;
};

// An exact frame rate: 25 is 25/1, 29.97 is 30000/1001.
struct Rational {
  int64_t num = 0, den = 1;
  double value() const { return double(num) / double(den); }
  bool operator==(const Rational&) const = default;
};
// Parses a decimal rate. NTSC rates written with 2 or 3 decimals (23.976, 29.97, 59.94,
// 119.88) become n*1000/1001; any other decimal is taken exactly (12.5 -> 25/2).
// Throws std::invalid_argument when not a positive finite number.
Rational parse_rate(std::string_view text);
std::string format_rate(Rational r);  // "25", "29.97", "12.5": what parse_rate reads back

struct Header {
  std::string version = "2.1";  // as written
  std::string name;
  std::string rate_text;        // the rate token as written
  Rational rate{25, 1};
  int64_t declared = 0;         // frame count the header declares
  bool operator==(const Header&) const = default;
};

struct Stream {
  Header header;
  std::vector<Frame> frames;
};

// ---------------------------------------------------------------------------------------
// Diagnostics

struct Diagnostic {
  std::string file;
  int64_t line = 0;   // 1-based; 0 when not about a line
  int64_t column = 0; // 1-based; 0 when not about a column
  std::string code;   // catalogue code, spec/fap-format.md ("E04", "W01")
  std::string message;
  std::string str(bool error) const;  // "file:line:col: error: message [E04]"
};

class ParseError : public std::runtime_error {
 public:
  explicit ParseError(Diagnostic d);
  const Diagnostic& diagnostic() const { return d_; }

 private:
  Diagnostic d_;
};

// ---------------------------------------------------------------------------------------
// The reader: streams frame by frame from a file, standard input ("-") or memory.

struct ReadOptions {
  bool strict = false;  // every deviation (W codes) becomes an error
  // Called for each tolerated deviation in lenient mode. Default: print to stderr.
  std::function<void(const Diagnostic&)> on_warning;
};

class Reader {
 public:
  // path "-" reads standard input. Throws ParseError (E00) when the file cannot be opened.
  static Reader open(const std::string& path, ReadOptions options = {});
  // Reads from memory; display_name names it in diagnostics. The text must outlive the reader.
  static Reader from_memory(std::string_view text, std::string display_name, ReadOptions options = {});

  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;
  ~Reader();

  const Header& header() const;
  // Reads the next frame into f; false at the end of the file (after the final checks).
  // Throws ParseError on any error.
  bool next(Frame& f);
  int64_t frames_read() const;
  int64_t warnings() const;  // tolerated deviations so far (lenient mode)
  const std::string& file() const;

 private:
  struct Impl;
  explicit Reader(std::unique_ptr<Impl>);
  std::unique_ptr<Impl> impl_;
};

Stream read_stream(const std::string& path, ReadOptions options = {});
Stream read_stream_from_memory(std::string_view text, std::string display_name, ReadOptions options = {});

// ---------------------------------------------------------------------------------------
// Masked-out FAPs: resolving frames to full values (spec/fap-format.md, "Policies")

enum class Policy { Hold, Zero, Interpolate };
// The policies by name, in the order tools list them (fap/format.cpp).
struct PolicyInfo {
  Policy policy;
  const char* name;     // "hold"
  const char* summary;  // "last value"
};
std::span<const PolicyInfo> policy_table();
Policy parse_policy(std::string_view name);  // a policy_table() name; throws std::invalid_argument
const char* policy_name(Policy p);

// Stateful over a stream: feed frames in order. Masks in the input are kept as they are;
// the output carries a value for every FAP (0 before a FAP is ever known).
class Resolver {
 public:
  explicit Resolver(Policy p = Policy::Hold) : policy_(p) {}
  // Returns the resolved frame: same number, mask = input mask, every value filled.
  Frame resolve(const Frame& in);
  // FAPs that have been transmitted (or interpolated from a transmitted one) so far.
  const std::bitset<kNumFaps>& known() const { return known_; }

 private:
  Policy policy_;
  Frame last_{};
  std::bitset<kNumFaps> known_;
};

// Frame-rate conversion over a stream of resolved frames (a Resolver's output, in order).
// Output frame k sits at time k / out; FAPs 3-68 are interpolated linearly between the two
// input frames around it, FAP 1/2 (categorical) come from the nearer one, masks are OR-ed.
class Resampler {
 public:
  Resampler(Rational in, Rational out, int64_t in_frames);
  // The output frames for in_frames input frames: the last one not after the last input.
  int64_t output_frames() const { return total_; }
  // Feeds the next input frame; returns the output frames it completes, in order.
  const std::vector<Frame>& push(const Frame& resolved);
  // After the last input: the output frames still due (the last input frame held).
  const std::vector<Frame>& finish();

 private:
  double in_, out_;  // the rates' values
  int64_t total_, next_ = 0, index_ = -1;
  Frame prev_{}, cur_{};
  std::vector<Frame> ready_;
};

// ---------------------------------------------------------------------------------------
// FAP 1 and FAP 2 through low-level recipes (spec/recipes.tsv, our own numbers)

using LowLevel = std::array<double, kNumFaps>;  // [n-1] is FAP n; [0], [1] unused
// The low-level FAP values of a viseme (0..14) or an expression (0..6) at full weight;
// all zero for an index out of range.
const LowLevel& viseme_recipe(int viseme);
const LowLevel& expression_recipe(int expression);
// The frame's viseme and expression as low-level values: viseme_select1 weighted by
// blend/63 and viseme_select2 by 1 - blend/63; each expression by its intensity/63.
LowLevel high_level_contribution(const Frame& f);
// A resolved frame with FAP 1/2 expanded: their contribution added to the low-level values
// (and the recipe FAPs marked transmitted). FAP 1/2 themselves are left as they are.
Frame expand_high_level(const Frame& resolved);

// ---------------------------------------------------------------------------------------
// The writer

enum class Dialect {
  Canonical,  // 2.1, LF, 68 flags, frame numbers from 0, shortest exact values
  Xface,      // what the Xface toolkit loads: 68 flags, the header name as one token
  Greta,      // what GRETA loads: integer values, 69 flags (69th 0), no FAP 1/2
};
// The dialects by name, in the order tools list them (fap/format.cpp).
struct DialectInfo {
  Dialect dialect;
  const char* name;     // "xface"
  const char* summary;  // "integers"
};
std::span<const DialectInfo> dialect_table();
Dialect parse_dialect(std::string_view name);  // a dialect_table() name; throws std::invalid_argument
const char* dialect_name(Dialect d);

// Writes to a C stdio stream with its own large buffer. Frame numbers are renumbered from 0.
class Writer {
 public:
  Writer(std::FILE* out, Dialect dialect = Dialect::Canonical);
  ~Writer();  // flushes
  void header(const Header& h);
  void frame(const Frame& f);
  void flush();  // throws std::runtime_error on a write error
  // What the dialect loses, for the caller to tell the user: GRETA rounds decimals and drops
  // FAP 1/2; Xface's header name is one token (blanks become '_', at most 254 bytes).
  int64_t rounded_values() const { return rounded_; }
  int64_t dropped_fap12() const { return dropped_; }
  bool header_name_changed() const { return name_changed_; }

 private:
  void emit(std::string_view s);
  std::FILE* out_;
  Dialect dialect_;
  std::string buf_;
  int64_t next_number_ = 0;
  int64_t rounded_ = 0, dropped_ = 0;
  bool name_changed_ = false;
};

std::string write_string(const Stream& s, Dialect dialect = Dialect::Canonical);

// Formats a value like C's "%g" (the dump format) and as the shortest exact decimal (the writer).
std::string format_g(double v);
std::string format_exact(double v);

// ---------------------------------------------------------------------------------------
// The FAP encoder: feature-point displacements to FAP values (the inverse of
// displacement = value x unit along the FAP's direction).

struct EncodeOptions {
  bool round = true;  // round to integers, as every .fap dialect expects
};
// Sets every displacement FAP whose feature point is present in both neutral and current
// (FAPs that cannot be observed stay masked out). Unidirectional FAPs are clamped at 0.
Frame encode_displacements(const FeaturePoints& neutral, const FeaturePoints& current, const Fapu& fapu,
                           EncodeOptions options = {});
// A rotation in radians, positive in the FAP's own direction (head_pitch: down), to AU.
double encode_rotation(int fap, double radians, EncodeOptions options = {});
// The displacement one FAP value makes at its feature point, in the face frame.
Vec3 displacement(int fap, double value, const Fapu& fapu);

// ---------------------------------------------------------------------------------------
// The binary MPEG-4 FBA bitstream (ISO/IEC 14496-2 face object; spec/fba-format.md)

struct FbaOptions {
  int fap_quant = 1;       // 0..31; 0 is lossless for whole values
  int intra_every = 0;     // an intra plane at least every N frames; 0: at frame 0 and mask changes only
  bool new_ranges = true;  // send the tightest ranges (false: the table's default ranges)
  bool time_code = true;   // a time code in every intra plane
  bool frame_rate = true;  // the frame rate in every intra plane (false: decoders assume 25)
  int partial_mask_type = 1;  // fap_mask_type written for a group sent in part: 1 or 2
  int lookahead = 1024;    // frames buffered to choose ranges (memory stays flat)
};

// Counts of what the encoder had to change to fit the bitstream.
struct FbaEncodeReport {
  int64_t frames = 0, intra_planes = 0, predictive_planes = 0, bits = 0, stuffing_bits = 0;
  int64_t clamped_fap12 = 0;     // FAP 1/2 fields outside their ranges, clamped
  bool rate_approximated = false;  // the rate has no exact FBA code: the nearest one is sent
};

// Writes an FBA stream to a C stdio stream, a frame at a time. Frame numbers are renumbered
// from 0; gaps between increasing input numbers become skip_frames. Throws
// std::invalid_argument for what the bitstream cannot carry (naming the frame and FAP).
class FbaWriter {
 public:
  FbaWriter(std::FILE* out, FbaOptions options = {});  // out may be null: bytes() collects
  ~FbaWriter();
  void header(const Header& h);  // the rate; the rest has no place in the bitstream
  void frame(const Frame& f);
  void flush();  // encodes what is buffered and ends the stream (once); throws on write errors
  const FbaEncodeReport& report() const;
  std::string& bytes();  // the stream when out is null

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};
std::string write_fba(const Stream& s, FbaOptions options = {});

// What one decoded plane said.
struct FbaPlane {
  bool intra = false;
  int fap_quant = 0;
  int64_t first_bit = 0, bits = 0;  // where the plane starts and its size
  int64_t skipped = 0;              // skip_frames before it
  bool has_rate = false;
  Rational rate{25, 1};
  bool has_time_code = false;
  int hours = 0, minutes = 0, seconds = 0;
};

// Reads an FBA stream a plane (a frame) at a time. Errors are ParseError with code E20..E28
// and the bit offset in the message (spec/fba-format.md, "Errors"). The header's version is
// "fba", its name the file's stem, its rate the first intra plane's and its declared count 0.
class FbaReader {
 public:
  static FbaReader open(const std::string& path);  // "-": standard input
  static FbaReader from_memory(std::string_view bytes, std::string display_name);
  FbaReader(FbaReader&&) noexcept;
  FbaReader& operator=(FbaReader&&) noexcept;
  ~FbaReader();
  const Header& header() const;
  bool next(Frame& f);  // false after the end-of-sequence code
  const FbaPlane& plane() const;  // the plane of the last frame
  int64_t frames_read() const;
  int64_t bits_read() const;
  const std::string& file() const;

 private:
  struct Impl;
  explicit FbaReader(std::unique_ptr<Impl>);
  std::unique_ptr<Impl> impl_;
};
Stream read_fba(std::string_view bytes, std::string display_name);

// True when the data starts like an FBA stream (a zero byte: no .fap file does).
bool looks_like_fba(std::string_view first_bytes);

// Either format, told apart by its first byte: the ASCII reader's interface.
class Source {
 public:
  static Source open(const std::string& path, ReadOptions options = {});  // "-": standard input
  static Source from_memory(std::string_view data, std::string display_name, ReadOptions options = {});
  Source(Source&&) noexcept;
  Source& operator=(Source&&) noexcept;
  ~Source();
  const Header& header() const;
  bool next(Frame& f);
  int64_t frames_read() const;
  int64_t warnings() const;
  const std::string& file() const;
  FbaReader* fba();  // null for a .fap file

 private:
  struct Impl;
  explicit Source(std::unique_ptr<Impl>);
  std::unique_ptr<Impl> impl_;
};

// Either format for writing: FBA when the path ends in ".fba", else the ASCII dialect.
bool is_fba_path(std::string_view path);
class Sink {
 public:
  Sink(std::FILE* out, bool fba, Dialect dialect = Dialect::Canonical, FbaOptions options = {});
  Sink(Sink&&) noexcept;
  ~Sink();
  void header(const Header& h);
  void frame(const Frame& f);
  void flush();
  Writer* ascii();      // null when writing FBA
  FbaWriter* fba();     // null when writing ASCII

 private:
  std::unique_ptr<Writer> ascii_;
  std::unique_ptr<FbaWriter> fba_;
};

}  // namespace fap
