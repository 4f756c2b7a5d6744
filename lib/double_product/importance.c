/* Transport importance for transport-weighted selection when no scene transport is at hand:
 * the wavelet-domain transport row of one unoccluded diffuse receiver. */
#include <math.h>
#include <stdlib.h>

#include "core/wl_internal.h"

wl_result wl_receiver_importance(wl_context ctx, unsigned n, const double normal[3], float *weights)
{
    if (!ctx) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_receiver_importance: ctx is NULL");
    if (!normal || !weights)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_receiver_importance: NULL argument");
    WL_CHECK(wl_check_cube_size(ctx, n));
    double nu[3];
    if (!wl_unit_vector(normal, nu))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_receiver_importance: the normal is zero or not finite");
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++) {
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                double c = d[0] * nu[0] + d[1] * nu[1] + d[2] * nu[2];
                weights[((size_t)f * n + j) * n + i] =
                    (float)((c > 0 ? c : 0) * wl_cube_texel_solid_angle(n, i, j) / WL_PI);
            }
    WL_CHECK(wl_haar_forward(ctx, n, 1, weights));
    for (size_t i = 0; i < 6 * (size_t)n * n; i++) weights[i] = fabsf(weights[i]);
    return WL_OK;
}
