/* Private to the library: the materials a scene can hold and their evaluation exactly as Mitsuba 3's
 * scalar_rgb BSDF::eval, plus the split value = albedo (RGB) x scalar transport that the wavelet
 * precompute wants. Pure math on plain structs: no context, no allocation. */
#ifndef WL_BSDF_H
#define WL_BSDF_H

#ifdef __cplusplus
extern "C" {
#endif

typedef enum wl_lobe_type {
    WL_LOBE_DIFFUSE = 0,        /* Mitsuba "diffuse" */
    WL_LOBE_ROUGHCONDUCTOR = 1  /* Mitsuba "roughconductor", isotropic */
} wl_lobe_type;

typedef enum wl_microfacet {
    WL_MICROFACET_BECKMANN = 0, /* Mitsuba's default for roughconductor */
    WL_MICROFACET_GGX = 1
} wl_microfacet;

/* One one-sided BSDF, in Mitsuba's parameters. */
typedef struct wl_lobe {
    wl_lobe_type type;
    double reflectance[3];          /* diffuse */
    wl_microfacet distribution;     /* roughconductor */
    double alpha;                   /* already clamped to >= 1e-4 as Mitsuba's configure() does */
    double eta[3], k[3];            /* complex IOR; material="none" is eta 0, k 1, i.e. F = 1 */
    double specular_reflectance[3]; /* 1 when absent */
} wl_lobe;

/* A scene material. One-sided: black whenever the viewer is not strictly in front (cos wi <= 0).
 * Two-sided (Mitsuba "twosided"): front lobe for cos wi > 0, back lobe (the same as front unless
 * twosided nested two bsdfs) for cos wi < 0, evaluated with both directions mirrored through the
 * tangent plane; cos wi == 0 is black on both. */
typedef struct wl_material {
    int twosided;
    wl_lobe front, back;
} wl_material;

/* Mitsuba's BSDF::eval(ctx, si, wo) for the Radiance transport mode: f(wi, wo) * cos(theta_o),
 * the cosine of the LIGHT direction included. wi points from the surface towards the viewer
 * (Mitsuba's si.wi), wo from the surface towards the light; n is the unit shading normal. All
 * world-space unit vectors; only their dot products matter since every lobe is isotropic. */
void wl_bsdf_eval(const wl_material *m, const double n[3], const double wi[3], const double wo[3],
                  double rgb[3]);

/* The split eval = albedo(side) * scalar(wi, wo), channel by channel, holds for every direction
 * pair iff this returns 1. It returns 0 (and a static reason in *why, if why is non-NULL) for a
 * roughconductor whose Fresnel term differs between channels (eta or k not grey). */
int wl_bsdf_factorable(const wl_material *m, const char **why);
/* The RGB factor of the side the viewer is on: back = 0 for cos wi > 0, 1 for cos wi < 0.
 * diffuse: reflectance; roughconductor: specular_reflectance. */
void wl_bsdf_albedo(const wl_material *m, int back, double rgb[3]);
/* The scalar factor: diffuse cos(theta_o) / pi; roughconductor D G F / (4 cos(theta_i)) with F
 * taken from channel 0 (exact when factorable). One-sidedness and two-sided flipping as in eval. */
double wl_bsdf_eval_scalar(const wl_material *m, const double n[3], const double wi[3],
                           const double wo[3]);

/* The model's pieces, exposed for tests. Local frame: z along the normal; the arguments are cosines
 * of unit vectors with the normal. */
double wl_microfacet_d(wl_microfacet type, double alpha, double cos_theta_m);
/* smith_g1(v, m): cos_v = v.n, v_dot_m = v.m. */
double wl_microfacet_g1(wl_microfacet type, double alpha, double cos_v, double v_dot_m);
/* Mitsuba's fresnel_conductor(cos_theta_i, eta + i k), unpolarised. */
double wl_fresnel_conductor(double cos_theta_i, double eta, double k);

#ifdef __cplusplus
}
#endif

#endif
