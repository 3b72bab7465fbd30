// The feri command line: one file per subcommand, registered in the table in feri.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <stdexcept>
#include <string>

namespace feri::tools {

// A subcommand's setup adds its options to `sub` and returns the action to run once the
// command line has been parsed. The action returns the process exit code.
using Action = std::function<int()>;
using Setup = Action (*)(CLI::App& sub);

struct Command {
  const char* name;
  const char* summary;
  Setup setup;  // nullptr in the binary that does not carry the command (see feri.cpp)
};

// A user-facing failure: main prints "feri: error: <what>" and exits with `code`.
struct Failure : std::runtime_error {
  Failure(const std::string& what, int code = 1) : std::runtime_error(what), code(code) {}
  int code;
};

Action setup_info(CLI::App&);
Action setup_dump(CLI::App&);
Action setup_check(CLI::App&);
Action setup_convert(CLI::App&);
Action setup_plot(CLI::App&);
Action setup_track(CLI::App&);
Action setup_fit(CLI::App&);
Action setup_render(CLI::App&);
Action setup_batch(CLI::App&);
Action setup_train(CLI::App&);
Action setup_eval(CLI::App&);

}  // namespace feri::tools
