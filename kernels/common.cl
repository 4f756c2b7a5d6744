/* Prepended to every program, after kernels/wl_contract.h (the constants the host shares):
 * definitions only the kernels share. OpenCL C 1.2, no extensions. */
