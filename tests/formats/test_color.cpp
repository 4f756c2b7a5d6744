// Colour-managed reading (lib/formats/image_io.cpp): an OpenEXR file's chromaticities converted
// into linear Rec. 709 / D65 as Mitsuba 3 converts them (through XYZ, no white-point adaptation),
// checked in double precision against published matrices (ACES AP0, Rec. 709) and against the
// defining property (each file primary and the file white keep their xy); Rec. 709 and untagged
// files unchanged bit for bit; XYZ, half pixels, Mitsuba's tolerance, degenerate chromaticities.
//   test_color [DIR]          also leaves each tagged file and our reading of it (NAME-ours.exr,
//                             untagged) in DIR, for tests/mitsuba/color.py
//   test_color --city PATH    data/hdri/city.exr: its tag, and its mean as Mitsuba reads it
#include <OpenImageIO/imageio.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "wl_test.h"

static std::string dir;

static std::string path(const std::string &name) { return dir + "/" + name; }

static bool contains(const char *hay, const std::string &needle) { return std::strstr(hay, needle.c_str()) != nullptr; }

static const float REC709[8] = {0.64f, 0.33f, 0.30f, 0.60f, 0.15f, 0.06f, 0.3127f, 0.3290f};
static const float AP0_D60[8] = {0.7347f, 0.2653f, 0.0f, 1.0f, 0.0001f, -0.0770f, 0.32168f, 0.33767f};
static const float REC2020_D50[8] = {0.708f, 0.292f, 0.170f, 0.797f, 0.131f, 0.046f, 0.3457f, 0.3585f};
static const float XYZ_E[8] = {1.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 1.0f / 3.0f, 1.0f / 3.0f};

// Published normalised primary matrices (XYZ = N rgb, white Y = 1), row-major:
// ACES AP0 with its D60 white (SMPTE ST 2065-1 / Academy TB-2014-004) and Rec. 709 with D65
// (0.3127, 0.3290), e.g. colour-science's sRGB matrix.
static const double AP0_TO_XYZ[9] = {0.9525523959, 0.0, 0.0000936786, 0.3439664498, 0.7281660966,
                                     -0.0721325464, 0.0, 0.0, 1.0088251844};
static const double REC709_TO_XYZ[9] = {0.41239080, 0.35758434, 0.18048079, 0.21263901, 0.71516868,
                                        0.07219232, 0.01933082, 0.11919478, 0.95053215};
// Mitsuba 3's Bitmap::convert from XYZ to RGB.
static const double MITSUBA_XYZ_TO_RGB[9] = {3.240479, -1.537150, -0.498535, -0.969256, 1.875991,
                                             0.041556, 0.055648, -0.204043, 1.057311};

// IEEE half rounding (to nearest even) of a value below 65504, by hand: 11 significant bits,
// or the subnormal quantum 2^-24 below 2^-14.
static double to_half(double x)
{
    if (std::fabs(x) < std::ldexp(1.0, -14)) return std::nearbyint(std::ldexp(x, 24)) * std::ldexp(1.0, -24);
    int e;
    double m = std::frexp(x, &e);
    return std::ldexp(std::nearbyint(std::ldexp(m, 11)), e - 11);
}

static void mul3(const double a[9], const double b[9], double out[9])
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            double s = 0;
            for (int k = 0; k < 3; k++) s += a[3 * r + k] * b[3 * k + c];
            out[3 * r + c] = s;
        }
}

// Gauss-Jordan with partial pivoting: a different route from the library's cofactors.
static void inverse3(const double m[9], double out[9])
{
    double a[3][6];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 6; c++) a[r][c] = c < 3 ? m[3 * r + c] : (c - 3 == r);
    for (int c = 0; c < 3; c++) {
        int p = c;
        for (int r = c + 1; r < 3; r++)
            if (std::fabs(a[r][c]) > std::fabs(a[p][c])) p = r;
        for (int k = 0; k < 6; k++) std::swap(a[c][k], a[p][k]);
        double d = a[c][c];
        for (int k = 0; k < 6; k++) a[c][k] /= d;
        for (int r = 0; r < 3; r++)
            if (r != c) {
                double f = a[r][c];
                for (int k = 0; k < 6; k++) a[r][k] -= f * a[c][k];
            }
    }
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) out[3 * r + c] = a[r][c + 3];
}

static void apply3(const double m[9], const double v[3], double out[3])
{
    for (int r = 0; r < 3; r++) out[r] = m[3 * r] * v[0] + m[3 * r + 1] * v[1] + m[3 * r + 2] * v[2];
}

// A 2:1 image with colours well inside and outside Rec. 709 (zero channels, so that wide-gamut
// primaries map to negative values), values in [0, 4).
static std::vector<float> test_image(unsigned w, unsigned h, bool half_exact)
{
    unsigned long long seed = 7;
    std::vector<float> v((size_t)w * h * 3);
    for (size_t k = 0; k < v.size(); k++) {
        float x = 4.0f * (float)wl_test_rand(&seed);
        if (k % 7 == 3) x = 0.0f;
        v[k] = half_exact ? (float)to_half(x) : x;
    }
    return v;
}

static void write_exr(const std::string &p, unsigned w, unsigned h, int nch, const std::vector<float> &px,
                      const float *chroma, bool half_pixels)
{
    auto out = OIIO::ImageOutput::create(p);
    OIIO::ImageSpec spec((int)w, (int)h, nch, half_pixels ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
    if (chroma) spec.attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8), chroma);
    bool ok = out && out->open(p, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close();
    if (!ok) {
        fprintf(stderr, "test setup: cannot write %s: %s\n", p.c_str(), OIIO::geterror().c_str());
        exit(1);
    }
}

// p with the tag, and beside it p-raw.exr without (the pixels a reader ignoring the tag takes).
static void write_tagged(const std::string &p, unsigned w, unsigned h, int nch, const std::vector<float> &px,
                         const float *chroma, bool half_pixels)
{
    write_exr(p, w, h, nch, px, chroma, half_pixels);
    write_exr(p.substr(0, p.size() - 4) + "-raw.exr", w, h, nch, px, nullptr, half_pixels);
}

static wl_env_report load_report(wl_context ctx, const std::string &p)
{
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
    wl_cubemap c = nullptr;
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), 2, NULL, &c, &rep));
    wl_cubemap_release(c);
    return rep;
}

static std::vector<float> read(wl_context ctx, const std::string &p, unsigned w, unsigned h)
{
    float *rgb = nullptr;
    unsigned rw = 0, rh = 0;
    CHECK_OK(ctx, wl_image_read(ctx, p.c_str(), &rgb, &rw, &rh));
    CHECK(rw == w && rh == h);
    std::vector<float> v(rgb, rgb + (size_t)w * h * 3);
    wl_image_free(rgb);
    return v;
}

// Our reading of p, also written untagged as NAME-ours.exr for the Mitsuba comparison.
static std::vector<float> read_and_keep(wl_context ctx, const std::string &name, unsigned w, unsigned h)
{
    std::vector<float> v = read(ctx, path(name + ".exr"), w, h);
    CHECK_OK(ctx, wl_image_write(ctx, path(name + "-ours.exr").c_str(), v.data(), w, h, 0.0f));
    return v;
}

// Largest |ours - m . src| over the image, relative to sum_c |m_rc src_c| (the scale of the
// terms the float result rounds).
static double worst_against(const std::vector<float> &ours, const std::vector<float> &src, const double m[9],
                            bool half_pixels)
{
    double worst = 0;
    for (size_t p = 0; p < src.size() / 3; p++) {
        double s[3] = {src[3 * p], src[3 * p + 1], src[3 * p + 2]}, want[3];
        apply3(m, s, want);
        for (int c = 0; c < 3; c++) {
            double scale = std::fabs(m[3 * c] * s[0]) + std::fabs(m[3 * c + 1] * s[1]) + std::fabs(m[3 * c + 2] * s[2]);
            double w = half_pixels ? to_half((float)want[c]) : want[c];
            double e = std::fabs(ours[3 * p + c] - w) / (scale + 1e-30);
            if (e > worst) worst = e;
        }
    }
    return worst;
}

static void test_ap0(wl_context ctx)
{
    const unsigned w = 64, h = 32;
    std::vector<float> src = test_image(w, h, false);
    write_tagged(path("ap0.exr"), w, h, 3, src, AP0_D60, false);
    wl_env_report rep = load_report(ctx, path("ap0.exr"));
    CHECK(rep.has_chromaticities == 1 && rep.color_conversion == WL_COLOR_PRIMARIES);
    CHECK(rep.transfer == WL_TRANSFER_LINEAR);
    CHECK(std::memcmp(rep.chromaticities, AP0_D60, sizeof AP0_D60) == 0);
    CHECK(rep.negative_clamped > 0); // AP0 reaches far outside Rec. 709
    // M = N709^-1 N_AP0 from the published matrices.
    double inv709[9], want[9];
    inverse3(REC709_TO_XYZ, inv709);
    mul3(inv709, AP0_TO_XYZ, want);
    double worst = 0;
    for (int k = 0; k < 9; k++) worst = std::fmax(worst, std::fabs(rep.color_matrix[k] - want[k]));
    printf("AP0 / D60 -> Rec. 709 / D65: matrix [%.7f %.7f %.7f; %.7f %.7f %.7f; %.7f %.7f %.7f], "
           "largest difference from the published matrices' %.2g\n", rep.color_matrix[0],
           rep.color_matrix[1], rep.color_matrix[2], rep.color_matrix[3], rep.color_matrix[4],
           rep.color_matrix[5], rep.color_matrix[6], rep.color_matrix[7], rep.color_matrix[8], worst);
    CHECK(worst < 1e-6);
    // A Bradford adaptation of D60 to D65 would move the matrix by ~1e-2: white maps to D60's XYZ.
    double one[3] = {1, 1, 1}, rgb[3], xyz[3];
    apply3(rep.color_matrix, one, rgb);
    apply3(REC709_TO_XYZ, rgb, xyz);
    CHECK_NEAR(xyz[0], 0.32168 / 0.33767, 1e-6);
    CHECK_NEAR(xyz[1], 1.0, 1e-6);
    CHECK_NEAR(xyz[2], (1 - 0.32168 - 0.33767) / 0.33767, 1e-6);
    // Pixels: the reported matrix (checked above) applied in double, rounded once to float.
    std::vector<float> ours = read_and_keep(ctx, "ap0", w, h);
    double e = worst_against(ours, src, rep.color_matrix, false);
    printf("AP0 pixels: worst error %.3g of the terms' scale (float: 6e-8)\n", e);
    CHECK(e < 1e-6);
    // The environment of a scene reads the same pixels: its cube equals the loader's.
    wl_environment env = nullptr;
    wl_cubemap a = nullptr, b = nullptr;
    CHECK_OK(ctx, wl_environment_load(ctx, path("ap0.exr").c_str(), 1.0, NULL, &env));
    CHECK_OK(ctx, wl_environment_cubemap(env, 4, &a));
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, path("ap0.exr").c_str(), 4, NULL, &b, NULL));
    size_t count = wl_cubemap_texel_count(a) * 3;
    double diff = 0;
    for (size_t k = 0; k < count; k++) diff = std::fmax(diff, std::fabs(wl_cubemap_data(a)[k] - wl_cubemap_data(b)[k]));
    CHECK(diff <= 1e-6);
    wl_cubemap_release(a);
    wl_cubemap_release(b);
    wl_environment_release(env);
}

// Half pixels, Rec. 2020 primaries, a D50 white: rounded back to half, as Mitsuba stores them.
static void test_rec2020_half(wl_context ctx)
{
    const unsigned w = 64, h = 32;
    std::vector<float> src = test_image(w, h, true);
    write_tagged(path("rec2020-d50-half.exr"), w, h, 3, src, REC2020_D50, true);
    wl_env_report rep = load_report(ctx, path("rec2020-d50-half.exr"));
    CHECK(rep.color_conversion == WL_COLOR_PRIMARIES);
    // Each file primary keeps its chromaticity, the file white (1, 1, 1) is D50 with Y = 1.
    const float *c = REC2020_D50;
    double worst = 0;
    for (int i = 0; i < 4; i++) {
        double e[3] = {i == 0 || i == 3 ? 1.0 : 0.0, i == 1 || i == 3 ? 1.0 : 0.0, i == 2 || i == 3 ? 1.0 : 0.0};
        double rgb[3], xyz[3];
        apply3(rep.color_matrix, e, rgb);
        apply3(REC709_TO_XYZ, rgb, xyz);
        double sum = xyz[0] + xyz[1] + xyz[2];
        worst = std::fmax(worst, std::fabs(xyz[0] / sum - c[2 * i]));
        worst = std::fmax(worst, std::fabs(xyz[1] / sum - c[2 * i + 1]));
        if (i == 3) worst = std::fmax(worst, std::fabs(xyz[1] - 1.0));
    }
    printf("Rec. 2020 / D50: primaries and white keep their xy within %.2g\n", worst);
    CHECK(worst < 1e-6);
    std::vector<float> ours = read_and_keep(ctx, "rec2020-d50-half", w, h);
    double e = worst_against(ours, src, rep.color_matrix, true);
    printf("Rec. 2020 half pixels: worst error %.3g of the terms' scale (one half ulp: 9.8e-4)\n", e);
    CHECK(e < 1e-3);
    size_t on_half = 0;
    for (float x : ours) on_half += to_half(x) == x;
    CHECK(on_half == ours.size());
}

// Rec. 709 / D65 tags (exact, or within Mitsuba's 1e-6 on the squared xy distances) change
// nothing; beyond it they convert. An untagged file and a tagged grey one are left alone.
static void test_unchanged(wl_context ctx)
{
    const unsigned w = 16, h = 8;
    std::vector<float> src = test_image(w, h, false);
    float near[8], far[8];
    std::memcpy(near, REC709, sizeof near);
    std::memcpy(far, REC709, sizeof far);
    near[6] += 0.0009f; // 8.1e-7 squared
    far[6] += 0.0011f;  // 1.21e-6
    struct { const char *name; const float *chroma; unsigned conversion; } cases[] = {
        {"rec709", REC709, WL_COLOR_NONE}, {"near709", near, WL_COLOR_NONE},
        {"far709", far, WL_COLOR_PRIMARIES}, {"untagged", nullptr, WL_COLOR_NONE}};
    for (auto &k : cases) {
        write_tagged(path(std::string(k.name) + ".exr"), w, h, 3, src, k.chroma, false);
        wl_env_report rep = load_report(ctx, path(std::string(k.name) + ".exr"));
        CHECK(rep.color_conversion == k.conversion);
        CHECK(rep.has_chromaticities == (k.chroma != nullptr));
        std::vector<float> ours = read_and_keep(ctx, k.name, w, h);
        bool same = std::memcmp(ours.data(), src.data(), src.size() * sizeof(float)) == 0;
        CHECK(same == (k.conversion == WL_COLOR_NONE));
        if (k.conversion == WL_COLOR_NONE)
            for (int j = 0; j < 9; j++) CHECK(rep.color_matrix[j] == (j % 4 == 0 ? 1.0 : 0.0));
    }
    std::vector<float> grey(w * h);
    for (size_t k = 0; k < grey.size(); k++) grey[k] = src[3 * k];
    write_tagged(path("grey-ap0.exr"), w, h, 1, grey, AP0_D60, false);
    wl_env_report rep = load_report(ctx, path("grey-ap0.exr"));
    CHECK(rep.has_chromaticities == 1 && rep.color_conversion == WL_COLOR_NONE);
    std::vector<float> ours = read(ctx, path("grey-ap0.exr"), w, h);
    for (size_t k = 0; k < grey.size(); k++) CHECK(ours[3 * k + 1] == grey[k]);
}

// Chromaticities of CIE XYZ itself: Mitsuba reads the pixels as XYZ and converts them with its
// own matrix.
static void test_xyz(wl_context ctx)
{
    const unsigned w = 16, h = 8;
    std::vector<float> src = test_image(w, h, false);
    write_tagged(path("xyz.exr"), w, h, 3, src, XYZ_E, false);
    wl_env_report rep = load_report(ctx, path("xyz.exr"));
    CHECK(rep.color_conversion == WL_COLOR_XYZ);
    CHECK(std::memcmp(rep.color_matrix, MITSUBA_XYZ_TO_RGB, sizeof MITSUBA_XYZ_TO_RGB) == 0);
    std::vector<float> ours = read_and_keep(ctx, "xyz", w, h);
    CHECK(worst_against(ours, src, MITSUBA_XYZ_TO_RGB, false) < 1e-6);
}

static void test_degenerate(wl_context ctx)
{
    float bad[8];
    std::memcpy(bad, REC709, sizeof bad);
    bad[2] = bad[0]; // green on red: no RGB space
    bad[3] = bad[1];
    std::vector<float> src = test_image(8, 4, false);
    std::string p = path("degenerate.exr");
    write_tagged(p, 8, 4, 3, src, bad, false);
    wl_cubemap c = nullptr;
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), 2, NULL, &c, NULL), WL_ERROR_BAD_DATA);
    CHECK(c == nullptr && contains(wl_last_error_message(ctx), p) &&
          contains(wl_last_error_message(ctx), "chromaticities"));
    float *rgb = (float *)&c;
    unsigned rw, rh;
    CHECK_ERR(ctx, wl_image_read(ctx, p.c_str(), &rgb, &rw, &rh), WL_ERROR_BAD_DATA);
    CHECK(rgb == nullptr);
    bad[3] = 0.6f;
    bad[7] = 0.0f; // a white with y = 0
    write_tagged(p, 8, 4, 3, src, bad, false);
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), 2, NULL, &c, NULL), WL_ERROR_BAD_DATA);
}

// city.exr (Blender): chromaticities near Rec. 709 with a D50-like white. Mitsuba 3.9.1's
// mi.Bitmap reads it with the per-channel mean (1.236018, 1.031911, 0.746435) (stored as
// (1.050345, 1.057692, 1.035343)).
static int test_city(wl_context ctx, const char *p)
{
    struct stat st;
    if (stat(p, &st) != 0) {
        fprintf(stderr, "%s is missing: run data/fetch.sh (tools/setup.sh does)\n", p);
        return 1;
    }
    wl_env_report rep = load_report(ctx, p);
    const float want[8] = {0.648447f, 0.330877f, 0.321187f, 0.597894f, 0.155901f, 0.0660563f, 0.345708f, 0.358541f};
    CHECK(rep.has_chromaticities && rep.color_conversion == WL_COLOR_PRIMARIES);
    for (int k = 0; k < 8; k++) CHECK_NEAR(rep.chromaticities[k], want[k], 1e-6);
    float *rgb = nullptr;
    unsigned w = 0, h = 0;
    CHECK_OK(ctx, wl_image_read(ctx, p, &rgb, &w, &h));
    double mean[3] = {0, 0, 0};
    for (size_t k = 0; k < (size_t)w * h; k++)
        for (int c = 0; c < 3; c++) mean[c] += rgb[3 * k + c];
    for (double &m : mean) m /= (double)w * h;
    wl_image_free(rgb);
    printf("%s: chromaticities converted, mean (%.6f, %.6f, %.6f), %zu negatives clamped in the cube\n",
           p, mean[0], mean[1], mean[2], rep.negative_clamped);
    CHECK_NEAR(mean[0], 1.236018, 2e-6);
    CHECK_NEAR(mean[1], 1.031911, 2e-6);
    CHECK_NEAR(mean[2], 0.746435, 2e-6);
    return 0;
}

int main(int argc, char **argv)
{
    wl_context ctx = wl_test_context();
    if (argc == 3 && !std::strcmp(argv[1], "--city")) {
        int rc = test_city(ctx, argv[2]);
        wl_context_release(ctx);
        return rc ? rc : wl_test_finish("test_color --city");
    }
    bool keep = argc == 2;
    if (keep) {
        dir = argv[1];
        mkdir(dir.c_str(), 0777);
    } else {
        const char *binary = getenv("WL_BINARY_DIR");
        std::string base = std::string(binary ? binary : "/tmp") + "/wl-color-XXXXXX";
        std::vector<char> buf(base.begin(), base.end());
        buf.push_back(0);
        if (!mkdtemp(buf.data())) {
            perror("mkdtemp");
            return 1;
        }
        dir = buf.data();
    }
    test_ap0(ctx);
    test_rec2020_half(ctx);
    test_unchanged(ctx);
    test_xyz(ctx);
    test_degenerate(ctx);
    wl_context_release(ctx);
    if (!wl_test_failures && !keep) {
        std::string cmd = "rm -rf '" + dir + "'";
        if (system(cmd.c_str()) != 0) fprintf(stderr, "could not remove %s\n", dir.c_str());
    }
    return wl_test_finish("test_color");
}
