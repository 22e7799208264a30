// The lane kernels (kernels.inc) on x86-64's baseline instruction set (SSE2).
#define FEEDTUNE_LANES_ISA lanes_baseline
#include "lanes/kernels.inc"
