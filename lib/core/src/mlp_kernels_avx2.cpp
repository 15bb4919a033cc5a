// The matrix-product kernels compiled for AVX2 (-mavx2 -mno-fma, lib/CMakeLists.txt): 8-float
// vectors.
#define FORMATION_MLP_WIDTH 8
#include "mlp_kernels_body.h"

FORMATION_MLP_DEFINE_ENTRY_POINTS(avx2)
