#include "formation/trainer/cli.h"

int main(int argc, char** argv) { return formation::trainer::run_cli(argc, argv); }
