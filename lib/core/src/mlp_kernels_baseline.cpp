// The matrix-product kernels compiled for the baseline instruction set (the build's -march; SSE2
// for the default x86-64): 4-float vectors. Flags: lib/CMakeLists.txt.
#define FORMATION_MLP_WIDTH 4
#include "mlp_kernels_body.h"

FORMATION_MLP_DEFINE_ENTRY_POINTS(baseline)
