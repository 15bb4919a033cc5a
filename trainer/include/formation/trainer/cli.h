// The `formation` command line: train | eval | sweep | inspect. Returns the process exit code:
// 0 success, 2 for any bad flag, config value or file (one line on stderr), 1 for other
// failures (e.g. a full disk), 128+signal when training stopped on SIGINT/SIGTERM.
#pragma once

#include <memory>
#include <string>

#include "formation/trainer/commands.h"
#include "formation/trainer/sweep.h"

namespace formation::trainer {

int run_cli(int argc, char** argv);

// What a command line asks for, every value checked: the subcommand and its request. Parsing
// reads the files a request is made of (--config, the config.toml of --resume) and writes
// nothing; run_cli then runs the request.
struct CommandLine {
  enum class Command { exit, train, eval, sweep, inspect };
  Command command = Command::exit;
  // Command::exit: what the process returns now, its output already printed (0 after --help or
  // --version, 2 after a flag CLI11 refused).
  int exit_code = 0;
  TrainRequest train;  // without ranks: run_cli sets them
  bool print_config = false;
  EvalRequest eval;
  SweepRequest sweep;
  std::string inspect_file;
  bool inspect_json = false;
};
// Parses command lines (CLI11: every subcommand's flags, the schemas' keys). parse() throws
// UsageError (one line naming the flag or file and the valid values) for a value or file the
// command cannot run with. One parser may parse many command lines, each on its own: building
// the app takes longer than parsing with it (the fuzz target parses millions).
class CommandLineParser {
 public:
  CommandLineParser();
  ~CommandLineParser();
  CommandLineParser(const CommandLineParser&) = delete;
  CommandLineParser& operator=(const CommandLineParser&) = delete;
  CommandLine parse(int argc, char** argv);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace formation::trainer
