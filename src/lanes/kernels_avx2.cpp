// The lane kernels (kernels.inc) on AVX2 (CMakeLists.txt compiles this file with -mavx2 and
// without FMA); kernels.cpp calls them only on a CPU that has AVX2.
#define FEEDTUNE_LANES_ISA lanes_avx2
#include "lanes/kernels.inc"
