// Fuzz target: the formation command line as CLI11 and the checks behind it parse it
// (CommandLineParser: every subcommand's flags, the config keys' values, seed lists, and the
// files a train or sweep request is made of; nothing runs, nothing is written). The input is
// argv after the program name, one argument per line (split on newline or NUL; a final
// newline adds no empty argument). Expected for a
// bad command line: UsageError, or an exit code of 2 after CLI11's message (0 after --help and
// --version). Anything else is a finding.
//
// An argument naming a device, FIFO or socket (/dev/stdin, /dev/zero) skips the input: reading
// one blocks or never ends, which is the shell's business and no parser's.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "formation/trainer/cli.h"
#include "formation/trainer/errors.h"

namespace {

bool names_a_special_file(const std::string& arg) {
  const auto special = [](const std::string& path) {
    std::error_code ec;
    const std::filesystem::file_status s = std::filesystem::status(path, ec);
    return !ec && std::filesystem::exists(s) && !std::filesystem::is_regular_file(s) &&
           !std::filesystem::is_directory(s);
  };
  const std::size_t eq = arg.find('=');
  return special(arg) || (eq != std::string::npos && special(arg.substr(eq + 1)));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace formation::trainer;
  std::vector<std::string> args{"formation"};
  std::string arg;
  for (std::size_t i = 0; i < size; ++i) {
    if (data[i] == '\n' || data[i] == '\0') {
      args.push_back(arg);
      arg.clear();
    } else {
      arg.push_back(static_cast<char>(data[i]));
    }
  }
  if (!arg.empty()) args.push_back(arg);  // a file's final newline ends the last argument
  for (std::size_t i = 1; i < args.size(); ++i) {
    if (names_a_special_file(args[i])) return 0;
  }
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // One parser for every input, as its contract allows (cli.h): building CLI11's app of a few
  // hundred options costs far more than a parse.
  static CommandLineParser parser;
  try {
    const CommandLine line = parser.parse(static_cast<int>(args.size()), argv.data());
    if (line.command == CommandLine::Command::exit && line.exit_code != 0 && line.exit_code != 2) {
      std::abort();
    }
  } catch (const UsageError&) {
  }
  return 0;
}
