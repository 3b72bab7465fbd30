// The batch manifest (`feri batch`): one render job per row, as a TSV file with a header
// row (columns fap and output required, face and options optional) or as JSON Lines (one
// object a line with the same keys). Parsing is text only, so that it can be fuzzed; the
// files a job names are checked by the caller.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace feri::batch {

struct Job {
  int row = 0;   // 0-based among the jobs: what --shard counts
  int line = 0;  // 1-based line of the manifest file
  std::string fap, output;           // as written (relative paths: to the manifest's folder)
  std::vector<std::string> faces;    // face models (.json) or photos; empty: the default face
  std::vector<std::string> options;  // render options, split as a shell splits words
};

struct ManifestError {
  int line = 0;  // 1-based; 0: the file as a whole
  std::string message;
};

struct Manifest {
  std::vector<Job> jobs;
  std::vector<ManifestError> errors;  // every bad row, in line order
};

// JSON Lines when the first line that is neither blank nor a '#' comment starts with '{';
// TSV otherwise. Blank lines and '#' comment lines are skipped in both forms.
Manifest parse_manifest(std::string_view text);

// Words as a POSIX shell splits them: blanks separate, '...' and "..." quote, a backslash
// escapes the next character (inside "..." only before " \ $ `). No expansions. Throws
// std::invalid_argument on an unterminated quote or a trailing backslash.
std::vector<std::string> split_words(std::string_view s);

// "FILE:LINE: message" lines (FILE alone for line 0), one per error.
std::string format_errors(const std::string& file, const std::vector<ManifestError>& errors);

}  // namespace feri::batch
