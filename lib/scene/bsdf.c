/* BSDF evaluation, term by term as Mitsuba 3 (v3.9.1) computes it, in double precision. Sources:
 * include/mitsuba/render/microfacet.h (eval l.185, G l.329, smith_g1 l.341, alpha >= 1e-4 l.425),
 * render/fresnel.h (fresnel_conductor l.93) and src/bsdfs/{diffuse,roughconductor,twosided}.cpp. */
#include <math.h>

#include "scene/bsdf.h"
#include "core/wl_internal.h"

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

double wl_microfacet_d(wl_microfacet type, double alpha, double cos_theta_m)
{
    double c2 = cos_theta_m * cos_theta_m;
    double s2 = c2 < 1.0 ? 1.0 - c2 : 0.0; /* m.x^2 + m.y^2 of a unit m */
    double a2 = alpha * alpha, result;
    if (type == WL_MICROFACET_BECKMANN) {
        result = exp(-(s2 / a2) / c2) / (WL_PI * a2 * c2 * c2);
    } else {
        double t = s2 / a2 + c2;
        result = 1.0 / (WL_PI * a2 * t * t);
    }
    /* Mitsuba zeroes tiny values "to prevent numerical issues in other stages"; this also makes the
     * lower hemisphere of m zero. */
    return result * cos_theta_m > 1e-20 ? result : 0.0;
}

double wl_microfacet_g1(wl_microfacet type, double alpha, double cos_v, double v_dot_m)
{
    double c2 = cos_v * cos_v;
    double xy_alpha_2 = alpha * alpha * (c2 < 1.0 ? 1.0 - c2 : 0.0);
    double tan_theta_alpha_2 = xy_alpha_2 / c2, result;
    if (type == WL_MICROFACET_BECKMANN) {
        /* Mitsuba's rational approximation (< 0.35% error), reproduced rather than the exact erf
         * form so that values match. */
        double a = 1.0 / sqrt(tan_theta_alpha_2), a_sqr = a * a;
        result = a >= 1.6 ? 1.0 : (3.535 * a + 2.181 * a_sqr) / (1.0 + 2.276 * a + 2.577 * a_sqr);
    } else {
        result = 2.0 / (1.0 + sqrt(1.0 + tan_theta_alpha_2));
    }
    if (xy_alpha_2 == 0.0) result = 1.0;
    /* A microfacet cannot be seen from the other side of the macro-surface. */
    if (v_dot_m * cos_v <= 0.0) result = 0.0;
    return result;
}

double wl_fresnel_conductor(double cos_theta_i, double eta_r, double eta_i)
{
    /* Mitsuba's form (after Moeller, "Optics"); safe_sqrt clamps at 0. */
    double c2 = cos_theta_i * cos_theta_i, s2 = 1.0 - c2, s4 = s2 * s2;
    double temp_1 = eta_r * eta_r - eta_i * eta_i - s2;
    double a_2_pb_2 = sqrt(fmax(0.0, temp_1 * temp_1 + 4.0 * eta_i * eta_i * eta_r * eta_r));
    double a = sqrt(fmax(0.0, 0.5 * (a_2_pb_2 + temp_1)));
    double term_1 = a_2_pb_2 + c2, term_2 = 2.0 * cos_theta_i * a;
    double r_s = (term_1 - term_2) / (term_1 + term_2);
    double term_3 = a_2_pb_2 * c2 + s4, term_4 = term_2 * s2;
    double r_p = r_s * (term_3 - term_4) / (term_3 + term_4);
    return 0.5 * (r_s + r_p);
}

/* The dot products a one-sided lobe needs, with the normal already oriented for the side. */
typedef struct lobe_args {
    double cos_i, cos_o; /* wi.n, wo.n */
    double cos_h;        /* H.n, H = normalize(wi + wo) */
    double i_dot_h, o_dot_h;
} lobe_args;

static lobe_args make_args(const double n[3], double sign, const double wi[3], const double wo[3])
{
    lobe_args a;
    double h[3] = {wi[0] + wo[0], wi[1] + wo[1], wi[2] + wo[2]};
    double len = sqrt(dot3(h, h));
    if (len > 0) {
        h[0] /= len;
        h[1] /= len;
        h[2] /= len;
    }
    a.cos_i = sign * dot3(wi, n);
    a.cos_o = sign * dot3(wo, n);
    a.cos_h = sign * dot3(h, n);
    a.i_dot_h = dot3(wi, h);
    a.o_dot_h = dot3(wo, h);
    return a;
}

/* The lobe's value without its RGB factor and, for conductors, without Fresnel: zero outside
 * the region where Mitsuba's eval is active. */
static double lobe_core(const wl_lobe *l, const lobe_args *a)
{
    if (!(a->cos_i > 0.0 && a->cos_o > 0.0)) return 0.0;
    if (l->type == WL_LOBE_DIFFUSE) return a->cos_o / WL_PI;
    double d = wl_microfacet_d(l->distribution, l->alpha, a->cos_h);
    if (d == 0.0) return 0.0;
    double g = wl_microfacet_g1(l->distribution, l->alpha, a->cos_i, a->i_dot_h) *
               wl_microfacet_g1(l->distribution, l->alpha, a->cos_o, a->o_dot_h);
    /* f cos(theta_o) = D G F / (4 cos_i cos_o) cos_o: the outgoing cosine cancels. */
    return d * g / (4.0 * a->cos_i);
}

/* Picks the lobe and normal orientation for the viewer's side; NULL when the value is black. */
static const wl_lobe *side_lobe(const wl_material *m, const double n[3], const double wi[3],
                                double *sign)
{
    double c = dot3(wi, n);
    *sign = 1.0;
    if (c > 0.0) return &m->front;
    if (c < 0.0 && m->twosided) {
        /* twosided.cpp mirrors wi and wo through the tangent plane (z *= -1); for isotropic lobes
         * that is the same as evaluating against -n. */
        *sign = -1.0;
        return &m->back;
    }
    return NULL;
}

void wl_bsdf_eval(const wl_material *m, const double n[3], const double wi[3], const double wo[3],
                  double rgb[3])
{
    double sign;
    rgb[0] = rgb[1] = rgb[2] = 0.0;
    const wl_lobe *l = side_lobe(m, n, wi, &sign);
    if (!l) return;
    lobe_args a = make_args(n, sign, wi, wo);
    double core = lobe_core(l, &a);
    if (core == 0.0) return;
    for (int c = 0; c < 3; c++) {
        if (l->type == WL_LOBE_DIFFUSE)
            rgb[c] = l->reflectance[c] * core;
        else
            rgb[c] = core * wl_fresnel_conductor(a.i_dot_h, l->eta[c], l->k[c]) *
                     l->specular_reflectance[c];
    }
}

static int lobe_factorable(const wl_lobe *l)
{
    if (l->type == WL_LOBE_DIFFUSE) return 1;
    return l->eta[0] == l->eta[1] && l->eta[1] == l->eta[2] && l->k[0] == l->k[1] &&
           l->k[1] == l->k[2];
}

int wl_bsdf_factorable(const wl_material *m, const char **why)
{
    int ok = lobe_factorable(&m->front) && (!m->twosided || lobe_factorable(&m->back));
    if (why) *why = ok ? "" : "roughconductor with a coloured (RGB) Fresnel term: eta or k differ "
                              "between channels";
    return ok;
}

void wl_bsdf_albedo(const wl_material *m, int back, double rgb[3])
{
    const wl_lobe *l = back && m->twosided ? &m->back : &m->front;
    const double *src = l->type == WL_LOBE_DIFFUSE ? l->reflectance : l->specular_reflectance;
    for (int c = 0; c < 3; c++) rgb[c] = back && !m->twosided ? 0.0 : src[c];
}

double wl_bsdf_eval_scalar(const wl_material *m, const double n[3], const double wi[3],
                           const double wo[3])
{
    double sign;
    const wl_lobe *l = side_lobe(m, n, wi, &sign);
    if (!l) return 0.0;
    lobe_args a = make_args(n, sign, wi, wo);
    double core = lobe_core(l, &a);
    if (core == 0.0 || l->type == WL_LOBE_DIFFUSE) return core;
    return core * wl_fresnel_conductor(a.i_dot_h, l->eta[0], l->k[0]);
}
