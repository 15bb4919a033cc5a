// SIGINT / SIGTERM ask the training loop to stop at the end of the current iteration, write a
// full checkpoint and exit; a second signal does the same (the loop checks once per iteration).
#pragma once

namespace formation::trainer {

void install_stop_handlers();
// 0 when no stop was requested, otherwise the signal number.
int stop_requested();
void clear_stop_request();  // tests

}  // namespace formation::trainer
