#include "tools/batch_plan.h"

#include <algorithm>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "render/video.h"
#include "tools/commands.h"
#include "tools/fap_input.h"

namespace feri::tools {
namespace fs = std::filesystem;
namespace {

std::string read_text(const fs::path& p) {
  if (p == "-") {
    std::ostringstream s;
    s << std::cin.rdbuf();
    if (std::cin.bad()) throw Failure("-: cannot read the manifest from standard input", 2);
    return s.str();
  }
  std::error_code ec;
  if (fs::is_directory(p, ec)) throw Failure(p.string() + ": is a directory, expected a manifest (TSV or JSON Lines)", 2);
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Failure(p.string() + ": cannot read the manifest", 2);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Checker {
  const fs::path& dir;
  int line;
  std::vector<batch::ManifestError>& errors;

  void error(const std::string& message) { errors.push_back({line, message}); }
  std::string resolve(const std::string& p) const { return (dir / p).lexically_normal().string(); }
  // Resolves `p` in place; an error unless it is a regular file.
  bool file(std::string& p, const std::string& what) {
    if (p.empty()) return true;
    p = resolve(p);
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return true;
    error(what + " " + p + (fs::exists(p, ec) ? " is not a file" : " does not exist"));
    return false;
  }
};

// The options column parsed by render's own option table (unknown options, bad values).
void parse_options(const batch::Job& job, RenderArgs& args, Checker& c) {
  CLI::App app;
  add_render_options(app, args, false);
  app.allow_extras();  // told below in the manifest's words
  std::vector<std::string> words(job.options.rbegin(), job.options.rend());  // CLI11 takes them reversed
  try {
    app.parse(words);
  } catch (const CLI::ParseError& e) {
    c.error("options: " + std::string(e.what()));
    return;
  }
  std::string unknown, stray;
  for (const std::string& w : app.remaining()) (w.size() > 1 && w[0] == '-' ? unknown : stray).append(" ").append(w);
  if (!unknown.empty())
    c.error("options: unknown render option" + unknown + " (the fap, output and face columns give the file, -o and the faces)");
  else if (!stray.empty())
    c.error("options: unexpected" + stray + " (render options take no further files)");
}

void check_job(PlannedJob& p, Checker& c, std::map<std::string, int>& outputs) {
  RenderArgs& a = p.args;
  a.fap = p.job.fap;
  if (c.file(a.fap, "FAP file")) {
    try {
      p.declared_frames = open_fap(a.fap).header().declared;
    } catch (const std::exception& e) {
      c.error(std::string("FAP file: ") + e.what());
    }
  }
  for (std::string face : p.job.faces) {
    const bool model = fs::path(face).extension() == ".json";
    if (c.file(face, model ? "face model" : "photo")) (model ? a.faces : a.photos).push_back(face);
  }
  parse_options(p.job, a, c);  // on failure the rest is still checked, with render's defaults
  c.file(a.audio, "--audio: sound file");
  if (!a.feri.empty() && a.feri != "default") c.file(a.feri, "--feri: wrinkle model");
  if (!a.contact_sheet.empty()) a.contact_sheet = c.resolve(a.contact_sheet);

  a.output = c.resolve(p.job.output);
  try {
    p.sequence = render::video_kind(a.output, a.kind).sequence;
  } catch (const std::exception& e) {
    c.error(std::string("output: ") + e.what());
  }
  std::error_code ec;
  const fs::path folder = fs::path(a.output).parent_path();
  if (!fs::is_directory(folder, ec)) c.error("output " + a.output + ": folder " + folder.string() + " does not exist");
  if (const auto [it, fresh] = outputs.emplace(a.output, c.line); !fresh)
    c.error("output " + a.output + " is also the output of line " + std::to_string(it->second));
}

}  // namespace

BatchPlan plan_batch(const fs::path& manifest) {
  BatchPlan plan;
  std::error_code ec;
  // Standard input's paths are relative to the working folder, as its results file is.
  plan.from_stdin = manifest == "-";
  plan.manifest = fs::absolute(plan.from_stdin ? fs::path("stdin") : manifest, ec).lexically_normal();
  batch::Manifest m = batch::parse_manifest(read_text(plan.from_stdin ? manifest : plan.manifest));
  plan.errors = std::move(m.errors);
  const fs::path dir = plan.manifest.parent_path();
  std::map<std::string, int> outputs;  // output -> the line that names it first
  for (batch::Job& job : m.jobs) {
    Checker c{dir, job.line, plan.errors};
    PlannedJob p;
    p.job = std::move(job);
    check_job(p, c, outputs);
    plan.jobs.push_back(std::move(p));
  }
  std::stable_sort(plan.errors.begin(), plan.errors.end(),
                   [](const batch::ManifestError& a, const batch::ManifestError& b) { return a.line < b.line; });
  return plan;
}

}  // namespace feri::tools
