// The `formation` command line: train | eval | inspect. Returns the process exit code:
// 0 success, 2 for any bad flag, config value or file (one line on stderr), 1 for other
// failures (e.g. a full disk), 128+signal when training stopped on SIGINT/SIGTERM.
#pragma once

namespace formation::trainer {

int run_cli(int argc, char** argv);

}  // namespace formation::trainer
