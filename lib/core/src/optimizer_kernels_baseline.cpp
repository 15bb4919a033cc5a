// The optimizer kernels compiled for the baseline instruction set (the build's -march; SSE2 for
// the default x86-64): 4-float vectors. Flags: lib/CMakeLists.txt.
#define FORMATION_OPTIMIZER_WIDTH 4
#include "optimizer_kernels_body.h"

FORMATION_OPTIMIZER_DEFINE_ENTRY_POINTS(baseline)
