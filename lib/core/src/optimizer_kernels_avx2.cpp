// The optimizer kernels compiled for AVX2 (-mavx2 -mno-fma, lib/CMakeLists.txt): 8-float vectors.
#define FORMATION_OPTIMIZER_WIDTH 8
#include "optimizer_kernels_body.h"

FORMATION_OPTIMIZER_DEFINE_ENTRY_POINTS(avx2)
