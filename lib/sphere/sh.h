/* Private to the library: the real spherical-harmonic recurrence (docs/CONVENTIONS.md) that the
 * host evaluator and the device tables of kernels/sphere/sh.cl share, and the layout constants of the
 * projection kernel. */
#ifndef WL_SH_H
#define WL_SH_H

#include "wl_contract.h" /* WL_SH_BLOCK, WL_SH_CHUNKS, WL_SH_RUN */

#define WL_SH_MAX_LOCAL WL_SH_CHUNKS /* more work-items than leaves would idle */

/* Coefficients of Q_l^m = a (z Q_{l-1}^m - b Q_{l-2}^m) for l >= m + 1 (b = 0 at l = m + 1) and
 * Q_m^m = a Q_{m-1}^{m-1} (l = m, with Q_{-1}^{-1} = 1; sqrt 2 folded in for m > 0). */
void wl_sh_recurrence(unsigned l, unsigned m, double *a, double *b);
/* All L^2 values at a unit direction of the world frame, index l^2 + l + m. */
void wl_sh_eval_unit(unsigned L, const double dir[3], double *out);

#endif
