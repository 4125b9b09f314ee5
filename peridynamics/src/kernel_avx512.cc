// The bond and state-based kernels built for one instruction set (see bond_kernel.inc and
// CMakeLists.txt).
#define PERISCALE_KERNEL_ISA isa_avx512
#include "bond_kernel.inc"
#include "state_kernel.inc"
