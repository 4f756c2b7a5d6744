/* The built-in procedural sky: an analytic blue-to-white sky, a dark ground and a small, very
 * bright sun, rendered into a lat-long image with each pixel a solid-angle weighted average
 * over its cell so that the sun's edge and the horizon come out smooth (docs/CONVENTIONS.md). */
#include <math.h>
#include <stdlib.h>

#include "core/wl_internal.h"


/* Sun: elevation 35 degrees, u = 0.3 (azimuth 108 degrees from -Z towards +X), radius 0.5 deg. */
#define SUN_ELEVATION_DEG 35.0
#define SUN_U 0.3
#define SUN_RADIUS_DEG 0.5
static const double sun_rgb[3] = {6000.0, 5600.0, 5000.0}; /* ~1e4 x the sky's mean of ~0.55 */
static const double zenith_rgb[3] = {0.16, 0.34, 0.85};
static const double horizon_rgb[3] = {0.85, 0.90, 1.00};
static const double ground_rgb[3] = {0.10, 0.085, 0.07};

#define ROW_SAMPLES 8   /* per pixel along v: the sky only depends on the elevation */
#define SUN_SAMPLES 32  /* per pixel edge, near the sun only */

static void sky_radiance(double cos_theta, double out[3])
{
    if (cos_theta <= 0) {
        for (int c = 0; c < 3; c++) out[c] = ground_rgb[c];
        return;
    }
    double t = pow(cos_theta, 0.45); /* stays whitish near the horizon, blue towards the zenith */
    for (int c = 0; c < 3; c++) out[c] = horizon_rgb[c] + t * (zenith_rgb[c] - horizon_rgb[c]);
}

/* Pixel (c, r) is Mitsuba's sample at u = (c + 0.5) / W, v = r / (H - 1); its cell spans one
 * column and one row spacing around that point, clipped at the poles. */
static void cell_v(unsigned r, unsigned h, double *v0, double *v1)
{
    *v0 = (r - 0.5) / (h - 1);
    *v1 = (r + 0.5) / (h - 1);
    if (*v0 < 0) *v0 = 0;
    if (*v1 > 1) *v1 = 1;
}

wl_result wl_procedural_sky(unsigned width, float *rgb_out)
{
    if (!rgb_out) return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT, "wl_procedural_sky: rgb_out is NULL");
    if (width < 4 || width % 2 || width > 65536)
        return wl_fail(NULL, WL_ERROR_INVALID_ARGUMENT,
                       "wl_procedural_sky: width %u must be even, between 4 and 65536", width);
    const unsigned w = width, h = width / 2;
    double sun[3];
    wl_latlong_to_dir(SUN_U, (90.0 - SUN_ELEVATION_DEG) / 180.0, sun);
    const double cos_sun = cos(SUN_RADIUS_DEG * WL_PI / 180.0);
    /* Beyond this angle from the sun a pixel's cell cannot touch the disk. */
    const double reach = SUN_RADIUS_DEG * WL_PI / 180.0 + 2.0 * (WL_PI / (h - 1) + 2.0 * WL_PI / w);

    for (unsigned r = 0; r < h; r++) {
        double v0, v1, row[3] = {0, 0, 0}, wsum = 0;
        cell_v(r, h, &v0, &v1);
        for (unsigned k = 0; k < ROW_SAMPLES; k++) {
            double theta = (v0 + (k + 0.5) / ROW_SAMPLES * (v1 - v0)) * WL_PI, s[3];
            double wt = sin(theta);
            sky_radiance(cos(theta), s);
            for (int c = 0; c < 3; c++) row[c] += wt * s[c];
            wsum += wt;
        }
        for (int c = 0; c < 3; c++) row[c] /= wsum;

        for (unsigned col = 0; col < w; col++) {
            float *px = rgb_out + ((size_t)r * w + col) * 3;
            double centre[3];
            wl_latlong_to_dir((col + 0.5) / w, (double)r / (h - 1), centre);
            double cosd = centre[0] * sun[0] + centre[1] * sun[1] + centre[2] * sun[2];
            double sun_part = 0;
            if (acos(fmin(1.0, fmax(-1.0, cosd))) < reach) {
                double hits = 0, all = 0;
                for (unsigned b = 0; b < SUN_SAMPLES; b++) {
                    double theta = (v0 + (b + 0.5) / SUN_SAMPLES * (v1 - v0)) * WL_PI;
                    double wt = sin(theta);
                    for (unsigned a = 0; a < SUN_SAMPLES; a++) {
                        double d[3], u = (col + (a + 0.5) / SUN_SAMPLES) / w;
                        wl_latlong_to_dir(u, theta / WL_PI, d);
                        if (d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2] >= cos_sun) hits += wt;
                        all += wt;
                    }
                }
                sun_part = hits / all;
            }
            for (int c = 0; c < 3; c++) px[c] = (float)(row[c] + sun_part * sun_rgb[c]);
        }
    }
    return WL_OK;
}
