// The matrix-product kernels compiled for AVX-512 (-mavx512{f,vl,dq,bw} -mno-fma,
// lib/CMakeLists.txt): 16-float vectors.
#define FORMATION_MLP_WIDTH 16
#include "mlp_kernels_body.h"

FORMATION_MLP_DEFINE_ENTRY_POINTS(avx512)
