// Baseline build of the splat kernels (the project's flags: SSE2 on x86-64, NEON on aarch64), 4 lanes.
#define GH_SPLAT_ISA baseline
#define GH_LANES 4
#define GH_SPLAT_PROJECT 1
#include "splat/kernels.inc"
