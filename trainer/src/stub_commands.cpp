#include <cstdio>

#include "formation/trainer/commands.h"
#include "formation/trainer/errors.h"

namespace formation::trainer {
int train_command(const TrainRequest&) { throw UsageError("train: not wired yet"); }
int eval_command(const EvalRequest&) { throw UsageError("eval: not wired yet"); }
int inspect_command(const std::filesystem::path&, bool) { throw UsageError("inspect: not wired yet"); }
}  // namespace formation::trainer
