// The optimizer kernels compiled for AVX-512 (-mavx512{f,vl,dq,bw} -mno-fma, lib/CMakeLists.txt):
// 16-float vectors.
#define FORMATION_OPTIMIZER_WIDTH 16
#include "optimizer_kernels_body.h"

FORMATION_OPTIMIZER_DEFINE_ENTRY_POINTS(avx512)
