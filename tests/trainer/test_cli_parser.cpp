// CommandLineParser in-process: one parser reused over many command lines gives what a fresh
// parser gives for each (the fuzz target relies on it, tests/fuzz/fuzz_cli.cpp), and a config
// file is read up to a bound, so --config /dev/zero ends in a message.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "formation/trainer/cli.h"
#include "formation/trainer/config.h"
#include "formation/trainer/errors.h"

namespace formation::trainer {
namespace {

namespace fs = std::filesystem;

CommandLine parse_with(CommandLineParser& parser, const std::vector<std::string>& line) {
  std::vector<std::string> args{"formation"};
  for (const std::string& a : line) args.push_back(a);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  return parser.parse(static_cast<int>(args.size()), argv.data());
}

void expect_same(const CommandLine& a, const CommandLine& b) {
  EXPECT_EQ(a.command, b.command);
  EXPECT_EQ(a.exit_code, b.exit_code);
  EXPECT_EQ(value_texts(a.train.config), value_texts(b.train.config));
  EXPECT_EQ(a.train.out, b.train.out);
  EXPECT_EQ(a.train.resume, b.train.resume);
  EXPECT_EQ(a.train.force, b.train.force);
  EXPECT_EQ(a.print_config, b.print_config);
  EXPECT_EQ(a.eval.checkpoint, b.eval.checkpoint);
  EXPECT_EQ(a.eval.episodes, b.eval.episodes);
  EXPECT_EQ(a.eval.seed, b.eval.seed);
  EXPECT_EQ(a.eval.controller, b.eval.controller);
  EXPECT_EQ(a.eval.trajectories, b.eval.trajectories);
  EXPECT_EQ(a.eval.trajectory_episodes, b.eval.trajectory_episodes);
  EXPECT_EQ(a.eval.json, b.eval.json);
  EXPECT_EQ(a.eval.threads, b.eval.threads);
  EXPECT_EQ(a.eval.backend, b.eval.backend);
  EXPECT_EQ(a.eval.env_overrides, b.eval.env_overrides);
  EXPECT_EQ(a.sweep.seeds, b.sweep.seeds);
  EXPECT_EQ(value_texts(a.sweep.config), value_texts(b.sweep.config));
  EXPECT_EQ(a.sweep.out, b.sweep.out);
  EXPECT_EQ(a.sweep.force, b.sweep.force);
  EXPECT_EQ(a.sweep.eval_seed, b.sweep.eval_seed);
  EXPECT_EQ(a.inspect_file, b.inspect_file);
  EXPECT_EQ(a.inspect_json, b.inspect_json);
}

TEST(CommandLineParser, AReusedParserParsesEachLineAsAFreshOne) {
  // Every flag that sets a variable in one line and is absent from the others.
  const std::vector<std::vector<std::string>> lines = {
      {"train", "--iterations", "7", "--gamma", "0.5", "--out", "a", "--force", "--print-config"},
      {"eval", "--checkpoint=x.bin", "--episodes=3", "--seed=9", "--controller=analytic",
       "--trajectories=t.csv", "--trajectory-episodes=2", "--set=r-safe=0.6", "--json",
       "--threads=3", "--backend=tbb"},
      {"sweep", "--seeds", "1-3", "--out", "s", "--force", "--eval-seed", "4", "--algo", "matd3"},
      {"inspect", "f.bin", "--json"},
      {"train"},
      {"eval", "--checkpoint", "y.bin"},
      {"sweep", "--seeds", "2"},
      {"inspect", "g.bin"},
      {"--version"},
  };
  CommandLineParser reused;
  for (const bool reverse : {false, true}) {
    for (std::size_t k = 0; k < lines.size(); ++k) {
      const std::vector<std::string>& line = lines[reverse ? lines.size() - 1 - k : k];
      SCOPED_TRACE(line.front() + " (line " + std::to_string(k) + (reverse ? ", reversed)" : ")"));
      CommandLineParser fresh;
      expect_same(parse_with(reused, line), parse_with(fresh, line));
    }
  }
}

TEST(CommandLineParser, AConfigFileIsReadUpToOneMiB) {
  const fs::path big =
      fs::temp_directory_path() / ("formation_cli_parser_" + std::to_string(::getpid()) + ".toml");
  {
    std::ofstream out(big);
    out << "seed = 3\n" << std::string(1 << 20, '#') << "\n";
  }
  CommandLineParser parser;
  try {
    parse_with(parser, {"train", "--config", big.string()});
    ADD_FAILURE() << "a config file of more than 1 MiB was read";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find(big.string() + ": the config file is larger than 1048576"),
              std::string::npos)
        << e.what();
  }
  fs::remove(big);
  if (!fs::exists("/dev/zero")) GTEST_SKIP() << "no /dev/zero on this system";
  EXPECT_THROW(parse_with(parser, {"train", "--config", "/dev/zero"}), UsageError);
}

}  // namespace
}  // namespace formation::trainer
