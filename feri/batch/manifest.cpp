#include "feri/batch/manifest.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace feri::batch {
namespace {

using json = nlohmann::json;

struct Line {
  int number;
  std::string_view text;
};

// The lines that carry content (not blank, not '#' comments), a trailing '\r' removed.
std::vector<Line> content_lines(std::string_view text) {
  std::vector<Line> lines;
  int number = 0;
  while (!text.empty()) {
    const size_t end = text.find('\n');
    std::string_view l = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view() : text.substr(end + 1);
    ++number;
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    const size_t first = l.find_first_not_of(" \t");
    if (first == std::string_view::npos || l[first] == '#') continue;
    lines.push_back({number, l});
  }
  return lines;
}

std::string trim(std::string_view s) {
  const size_t a = s.find_first_not_of(" \t"), b = s.find_last_not_of(" \t");
  return a == std::string_view::npos ? std::string() : std::string(s.substr(a, b - a + 1));
}

std::vector<std::string_view> split_tabs(std::string_view l) {
  std::vector<std::string_view> fields;
  for (size_t start = 0;;) {
    const size_t tab = l.find('\t', start);
    fields.push_back(l.substr(start, tab == std::string_view::npos ? std::string_view::npos : tab - start));
    if (tab == std::string_view::npos) return fields;
    start = tab + 1;
  }
}

// "a.jpg; b.json" -> {"a.jpg", "b.json"}; empty entries dropped.
std::vector<std::string> split_faces(std::string_view s) {
  std::vector<std::string> faces;
  for (size_t start = 0; start <= s.size();) {
    const size_t semi = std::min(s.find(';', start), s.size());
    if (std::string f = trim(s.substr(start, semi - start)); !f.empty()) faces.push_back(std::move(f));
    start = semi + 1;
  }
  return faces;
}

// A job's columns are complete and its options split; else the error for its line.
bool finish_job(Job& job, const std::string& options, std::vector<ManifestError>& errors) {
  if (job.fap.empty()) errors.push_back({job.line, "no FAP file (the fap column is empty)"});
  if (job.output.empty()) errors.push_back({job.line, "no output (the output column is empty)"});
  try {
    std::vector<std::string> words = split_words(options);
    job.options.insert(job.options.end(), words.begin(), words.end());
  } catch (const std::invalid_argument& e) {
    errors.push_back({job.line, std::string("options: ") + e.what()});
    return false;
  }
  return !job.fap.empty() && !job.output.empty();
}

const char* const kColumns[] = {"fap", "output", "face", "options"};

Manifest parse_tsv(const std::vector<Line>& lines) {
  Manifest m;
  std::vector<std::string> header;
  for (std::string_view f : split_tabs(lines.front().text)) header.push_back(trim(f));
  int column_of[4] = {-1, -1, -1, -1};
  for (size_t c = 0; c < header.size(); ++c) {
    const auto known = std::find(std::begin(kColumns), std::end(kColumns), header[c]);
    if (known == std::end(kColumns))
      m.errors.push_back({lines.front().number, "unknown column '" + header[c] + "' (the columns are fap, output, face, options)"});
    else if (column_of[known - std::begin(kColumns)] >= 0)
      m.errors.push_back({lines.front().number, "column '" + header[c] + "' appears twice"});
    else
      column_of[known - std::begin(kColumns)] = int(c);
  }
  for (int k = 0; k < 2; ++k)
    if (column_of[k] < 0)
      m.errors.push_back({lines.front().number, std::string("the header has no '") + kColumns[k] + "' column"});
  if (!m.errors.empty()) return m;
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string_view> fields = split_tabs(lines[i].text);
    if (fields.size() > header.size()) {
      m.errors.push_back({lines[i].number, std::to_string(fields.size()) + " fields, the header has " +
                                               std::to_string(header.size()) + " (a tab too many?)"});
      continue;
    }
    auto field = [&](int k) { return column_of[k] >= 0 && size_t(column_of[k]) < fields.size() ? fields[size_t(column_of[k])] : ""; };
    Job job;
    job.line = lines[i].number;
    job.fap = trim(field(0));
    job.output = trim(field(1));
    job.faces = split_faces(field(2));
    if (finish_job(job, std::string(field(3)), m.errors)) m.jobs.push_back(std::move(job));
  }
  return m;
}

// A string, or (for face and options) an array of strings.
std::vector<std::string> strings_of(const json& v, const std::string& key, bool list_allowed) {
  if (v.is_string()) return {v.get<std::string>()};
  if (list_allowed && v.is_array() &&
      std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_string(); }))
    return v.get<std::vector<std::string>>();
  throw std::invalid_argument("'" + key + "' must be a string" + (list_allowed ? " or an array of strings" : ""));
}

Manifest parse_json_lines(const std::vector<Line>& lines) {
  Manifest m;
  for (const Line& l : lines) {
    Job job;
    job.line = l.number;
    std::string options;
    try {
      const json o = json::parse(l.text);
      if (!o.is_object()) throw std::invalid_argument("expected a JSON object {\"fap\": ..., \"output\": ...}");
      for (const auto& [key, value] : o.items()) {
        if (key == "fap") job.fap = strings_of(value, key, false).front();
        else if (key == "output") job.output = strings_of(value, key, false).front();
        else if (key == "face")
          for (const std::string& f : strings_of(value, key, true)) {
            std::vector<std::string> fs = split_faces(f);
            job.faces.insert(job.faces.end(), fs.begin(), fs.end());
          }
        else if (key == "options") {
          if (value.is_array()) job.options = strings_of(value, key, true);  // words already
          else options = strings_of(value, key, false).front();
        } else
          throw std::invalid_argument("unknown key '" + key + "' (the keys are fap, output, face, options)");
      }
    } catch (const std::exception& e) {  // json::exception and ours
      m.errors.push_back({l.number, e.what()});
      continue;
    }
    job.fap = trim(job.fap);
    job.output = trim(job.output);
    if (finish_job(job, options, m.errors)) m.jobs.push_back(std::move(job));
  }
  return m;
}

}  // namespace

std::vector<std::string> split_words(std::string_view s) {
  std::vector<std::string> words;
  std::string word;
  bool in_word = false;
  for (size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == ' ' || c == '\t' || c == '\n') {
      if (in_word) words.push_back(std::move(word));
      word.clear();
      in_word = false;
      continue;
    }
    in_word = true;
    if (c == '\\') {
      if (++i == s.size()) throw std::invalid_argument("a backslash ends the text");
      word += s[i];
    } else if (c == '\'') {
      const size_t end = s.find('\'', i + 1);
      if (end == std::string_view::npos) throw std::invalid_argument("unterminated ' quote");
      word.append(s.substr(i + 1, end - i - 1));
      i = end;
    } else if (c == '"') {
      for (++i;; ++i) {
        if (i >= s.size()) throw std::invalid_argument("unterminated \" quote");
        if (s[i] == '"') break;
        if (s[i] == '\\' && i + 1 < s.size() && std::string_view("\"\\$`").find(s[i + 1]) != std::string_view::npos) ++i;
        word += s[i];
      }
    } else {
      word += c;
    }
  }
  if (in_word) words.push_back(std::move(word));
  return words;
}

Manifest parse_manifest(std::string_view text) {
  const std::vector<Line> lines = content_lines(text);
  Manifest m;
  if (lines.empty()) {
    m.errors.push_back({0, "the manifest has no jobs (and no header row)"});
    return m;
  }
  const std::string first = trim(lines.front().text);
  m = first.front() == '{' ? parse_json_lines(lines) : parse_tsv(lines);
  for (size_t i = 0; i < m.jobs.size(); ++i) m.jobs[i].row = int(i);
  std::stable_sort(m.errors.begin(), m.errors.end(),
                   [](const ManifestError& a, const ManifestError& b) { return a.line < b.line; });
  return m;
}

std::string format_errors(const std::string& file, const std::vector<ManifestError>& errors) {
  std::string s;
  for (const ManifestError& e : errors) {
    s.append(file);
    if (e.line > 0) s.append(":").append(std::to_string(e.line));
    s.append(": ").append(e.message).append("\n");
  }
  return s;
}

}  // namespace feri::batch
