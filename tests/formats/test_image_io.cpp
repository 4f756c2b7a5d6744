// Lat-long files: round trips through EXR, HDR and PNG, 1/2/4-channel inputs, and every refusal
// (missing, not an image, not 2:1, NaN/Inf with and without clamping, negatives), plus atomic
// writes. OIIO is used here only to make inputs the library itself never writes.
#include <OpenImageIO/imageio.h>

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "wl_test.h"

static std::string dir;

static std::string path(const char *name) { return dir + "/" + name; }

static bool contains(const char *hay, const std::string &needle) { return std::strstr(hay, needle.c_str()) != nullptr; }

static void write_oiio(const std::string &p, int w, int h, int nch, const std::vector<float> &px)
{
    auto out = OIIO::ImageOutput::create(p);
    OIIO::ImageSpec spec(w, h, nch, OIIO::TypeDesc::FLOAT);
    bool ok = out && out->open(p, spec) && out->write_image(OIIO::TypeDesc::FLOAT, px.data()) && out->close();
    if (!ok) {
        fprintf(stderr, "test setup: cannot write %s: %s\n", p.c_str(), OIIO::geterror().c_str());
        exit(1);
    }
}

static std::vector<float> random_image(unsigned w, unsigned h, unsigned long long seed, float scale)
{
    std::vector<float> v((size_t)w * h * 3);
    for (float &x : v) x = scale * (float)wl_test_rand(&seed);
    return v;
}

static bool cubes_equal(wl_cubemap a, wl_cubemap b, double tol)
{
    size_t count = wl_cubemap_texel_count(a) * 3;
    if (count != wl_cubemap_texel_count(b) * 3) return false;
    for (size_t k = 0; k < count; k++)
        if (!(std::fabs((double)wl_cubemap_data(a)[k] - wl_cubemap_data(b)[k]) <= tol * (1 + std::fabs(wl_cubemap_data(b)[k]))))
            return false;
    return true;
}

static void test_exr_round_trip(wl_context ctx)
{
    const unsigned w = 64, h = 32, n = 8;
    std::vector<float> img = random_image(w, h, 1, 10.0f);
    std::string p = path("round.exr");
    CHECK_OK(ctx, wl_image_write(ctx, p.c_str(), img.data(), w, h, 0.0f));
    wl_cubemap loaded, direct;
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
    std::memset(&rep, 0xff, sizeof rep);
    rep.size = sizeof rep;
    wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), n, &opts, &loaded, &rep));
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, img.data(), w, h, n, &direct));
    CHECK(cubes_equal(loaded, direct, 0)); // float EXR is lossless
    float maxv = 0;
    for (float x : img) maxv = std::fmax(maxv, x);
    CHECK(rep.width == w && rep.height == h && rep.channels == 3);
    CHECK(rep.negative_clamped == 0 && rep.nonfinite_clamped == 0);
    CHECK(rep.max_value == maxv);
    // No chromaticities: linear, unconverted, the identity reported.
    CHECK(rep.transfer == WL_TRANSFER_LINEAR && rep.color_conversion == WL_COLOR_NONE);
    CHECK(rep.has_chromaticities == 0);
    for (int k = 0; k < 9; k++) CHECK(rep.color_matrix[k] == (k % 4 == 0 ? 1.0 : 0.0));
    // The report follows the size rule: an unset size is refused, naming the struct.
    wl_env_report unset;
    std::memset(&unset, 0, sizeof unset);
    wl_cubemap none = nullptr;
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), n, &opts, &none, &unset), WL_ERROR_INVALID_ARGUMENT);
    CHECK(none == nullptr && contains(wl_last_error_message(ctx), "wl_env_report"));
    // The cube written back as lat-long reads back as the same cube at the cube's resolution.
    std::string q = path("cube.exr");
    CHECK_OK(ctx, wl_cubemap_save_latlong(loaded, q.c_str(), 4 * n));
    wl_cubemap again;
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, q.c_str(), n, NULL, &again, NULL));
    double err = 1;
    CHECK_OK(ctx, wl_cubemap_rel_l2(loaded, again, &err));
    printf("cube -> lat-long (4n) -> cube: rel L2 %.3g\n", err);
    CHECK(err < 0.25);
    wl_cubemap_release(again);
    wl_cubemap_release(loaded);
    wl_cubemap_release(direct);
}

static void test_hdr_round_trip(wl_context ctx)
{
    const unsigned w = 32, h = 16;
    std::vector<float> img = random_image(w, h, 2, 100.0f);
    for (float &x : img) x += 0.5f; // RGBE has one exponent per pixel: keep channels comparable
    std::string p = path("round.hdr");
    CHECK_OK(ctx, wl_image_write(ctx, p.c_str(), img.data(), w, h, 0.0f));
    wl_cubemap loaded, direct;
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), 4, NULL, &loaded, NULL));
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, img.data(), w, h, 4, &direct));
    CHECK(cubes_equal(loaded, direct, 0.02));
    wl_cubemap_release(loaded);
    wl_cubemap_release(direct);
}

static double srgb_encode(double x) { return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1 / 2.4) - 0.055; }
static double srgb_decode(double x) { return x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4); }

// PNG stores sRGB bytes: writing applies exposure and the OETF, reading the EOTF.
static void test_png_round_trip(wl_context ctx)
{
    const unsigned w = 32, h = 16, n = 4;
    std::vector<float> img = random_image(w, h, 3, 2.0f), expect(img.size());
    for (size_t k = 0; k < img.size(); k++) {
        double x = std::fmin(1.0, img[k] * 0.5); // exposure -1
        expect[k] = (float)srgb_decode(std::lround(255 * srgb_encode(x)) / 255.0);
    }
    std::string p = path("tone.png");
    CHECK_OK(ctx, wl_image_write(ctx, p.c_str(), img.data(), w, h, -1.0f));
    wl_cubemap loaded, want;
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), n, NULL, &loaded, &rep));
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, expect.data(), w, h, n, &want));
    CHECK(cubes_equal(loaded, want, 1e-6));
    CHECK(rep.channels == 3 && rep.transfer == WL_TRANSFER_SRGB && rep.color_conversion == WL_COLOR_NONE);
    wl_cubemap_release(loaded);
    wl_cubemap_release(want);
    std::string j = path("tone.jpg");
    CHECK_OK(ctx, wl_image_write(ctx, j.c_str(), img.data(), w, h, 0.0f));
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, j.c_str(), n, NULL, &loaded, NULL));
    wl_cubemap_release(loaded);
}

static void test_channels(wl_context ctx)
{
    const int w = 16, h = 8;
    std::vector<float> rgb = random_image(w, h, 4, 3.0f), grey((size_t)w * h), ga((size_t)w * h * 2),
                       rgba((size_t)w * h * 4), grey3((size_t)w * h * 3);
    for (size_t p = 0; p < (size_t)w * h; p++) {
        grey[p] = rgb[p * 3];
        ga[p * 2] = rgb[p * 3];
        ga[p * 2 + 1] = 0.25f;
        for (int c = 0; c < 3; c++) {
            rgba[p * 4 + c] = rgb[p * 3 + c];
            grey3[p * 3 + c] = rgb[p * 3];
        }
        rgba[p * 4 + 3] = 0.5f;
    }
    write_oiio(path("grey.exr"), w, h, 1, grey);
    write_oiio(path("ga.exr"), w, h, 2, ga);
    write_oiio(path("rgba.exr"), w, h, 4, rgba);
    write_oiio(path("five.exr"), w, h, 5, std::vector<float>((size_t)w * h * 5, 1.0f));
    wl_cubemap a, b;
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, grey3.data(), w, h, 2, &b));
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, path("grey.exr").c_str(), 2, NULL, &a, &rep));
    CHECK(rep.channels == 1 && cubes_equal(a, b, 0));
    wl_cubemap_release(a);
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, path("ga.exr").c_str(), 2, NULL, &a, &rep));
    CHECK(rep.channels == 2 && cubes_equal(a, b, 0));
    wl_cubemap_release(a);
    wl_cubemap_release(b);
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, rgb.data(), w, h, 2, &b));
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, path("rgba.exr").c_str(), 2, NULL, &a, &rep));
    CHECK(rep.channels == 4 && cubes_equal(a, b, 0));
    wl_cubemap_release(a);
    wl_cubemap_release(b);
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, path("five.exr").c_str(), 2, NULL, &a, NULL), WL_ERROR_BAD_DATA);
    CHECK(contains(wl_last_error_message(ctx), "5 channels"));
}

static void test_refusals(wl_context ctx)
{
    wl_cubemap c = (wl_cubemap)1;
    std::string missing = path("no-such-file.exr");
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, missing.c_str(), 4, NULL, &c, NULL), WL_ERROR_IO);
    CHECK(c == NULL && contains(wl_last_error_message(ctx), missing));

    std::string garbage = path("garbage.exr");
    FILE *f = fopen(garbage.c_str(), "wb");
    fputs("this is not an OpenEXR file, just text pretending to be one\n", f);
    fclose(f);
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, garbage.c_str(), 4, NULL, &c, NULL), WL_ERROR_IO);
    CHECK(contains(wl_last_error_message(ctx), garbage));
    std::string empty = path("empty.png");
    fclose(fopen(empty.c_str(), "wb"));
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, empty.c_str(), 4, NULL, &c, NULL), WL_ERROR_IO);
    CHECK(contains(wl_last_error_message(ctx), empty));
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, dir.c_str(), 4, NULL, &c, NULL), WL_ERROR_IO);

    std::vector<float> odd = random_image(30, 20, 5, 1.0f);
    std::string shape = path("shape.exr");
    CHECK_OK(ctx, wl_image_write(ctx, shape.c_str(), odd.data(), 30, 20, 0.0f));
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, shape.c_str(), 4, NULL, &c, NULL), WL_ERROR_BAD_DATA);
    CHECK(contains(wl_last_error_message(ctx), "30x20") && contains(wl_last_error_message(ctx), shape));
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, shape.c_str(), 3, NULL, &c, NULL), WL_ERROR_INVALID_ARGUMENT);

    // Non-finite values: refused with the count and the first position, or replaced on request.
    const unsigned w = 16, h = 8;
    std::vector<float> img = random_image(w, h, 6, 4.0f), clean = img;
    float peak = 0;
    for (float x : img) peak = std::fmax(peak, x);
    img[(1 * w + 3) * 3 + 2] = NAN;
    img[(5 * w + 9) * 3 + 0] = INFINITY;
    img[(6 * w + 2) * 3 + 1] = -INFINITY;
    img[(7 * w + 7) * 3 + 1] = NAN;
    clean[(1 * w + 3) * 3 + 2] = 0;
    clean[(5 * w + 9) * 3 + 0] = peak;
    clean[(6 * w + 2) * 3 + 1] = 0;
    clean[(7 * w + 7) * 3 + 1] = 0;
    std::string nanp = path("nan.exr");
    CHECK_OK(ctx, wl_image_write(ctx, nanp.c_str(), img.data(), w, h, 0.0f));
    CHECK_ERR(ctx, wl_cubemap_load_latlong(ctx, nanp.c_str(), 4, NULL, &c, NULL), WL_ERROR_BAD_DATA);
    const char *msg = wl_last_error_message(ctx);
    CHECK(contains(msg, nanp) && contains(msg, "4 pixel values") && contains(msg, "(x 3, y 1)"));
    wl_env_options opts = WL_ENV_OPTIONS_DEFAULT;
    opts.clamp = 1;
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
    wl_cubemap want;
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, nanp.c_str(), 4, &opts, &c, &rep));
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, clean.data(), w, h, 4, &want));
    CHECK(rep.nonfinite_clamped == 4 && rep.negative_clamped == 0 && rep.max_value == peak);
    CHECK(cubes_equal(c, want, 0));
    wl_cubemap_release(c);
    wl_cubemap_release(want);

    // Negatives are always set to 0 and counted, clamp or not.
    std::vector<float> neg = random_image(w, h, 7, 1.0f), pos = neg;
    size_t count = 0;
    for (size_t k = 0; k < neg.size(); k += 7) {
        neg[k] = -neg[k] - 0.1f;
        pos[k] = 0;
        count++;
    }
    std::string negp = path("neg.exr");
    CHECK_OK(ctx, wl_image_write(ctx, negp.c_str(), neg.data(), w, h, 0.0f));
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, negp.c_str(), 4, NULL, &c, &rep));
    CHECK_OK(ctx, wl_cubemap_from_latlong(ctx, pos.data(), w, h, 4, &want));
    CHECK(rep.negative_clamped == count && rep.nonfinite_clamped == 0);
    CHECK(cubes_equal(c, want, 0));
    wl_cubemap_release(c);
    wl_cubemap_release(want);
}

static void test_writes(wl_context ctx)
{
    std::vector<float> img = random_image(8, 4, 8, 1.0f);
    std::string bad = dir + "/no-such-folder/out.exr";
    CHECK_ERR(ctx, wl_image_write(ctx, bad.c_str(), img.data(), 8, 4, 0.0f), WL_ERROR_IO);
    CHECK(contains(wl_last_error_message(ctx), bad));
    CHECK_ERR(ctx, wl_image_write(ctx, path("x.bmp").c_str(), img.data(), 8, 4, 0.0f), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(ctx, wl_image_write(ctx, path("x.exr").c_str(), img.data(), 0, 4, 0.0f), WL_ERROR_INVALID_ARGUMENT);
    // A write over an existing file replaces it whole.
    std::string p = path("replace.exr");
    CHECK_OK(ctx, wl_image_write(ctx, p.c_str(), img.data(), 8, 4, 0.0f));
    std::vector<float> big = random_image(64, 32, 9, 1.0f);
    CHECK_OK(ctx, wl_image_write(ctx, p.c_str(), big.data(), 64, 32, 0.0f));
    wl_env_report rep = WL_ENV_REPORT_DEFAULT;
    wl_cubemap c;
    CHECK_OK(ctx, wl_cubemap_load_latlong(ctx, p.c_str(), 1, NULL, &c, &rep));
    CHECK(rep.width == 64);
    wl_cubemap_release(c);
    // No temporary file is left behind, after successes or failures.
    DIR *d = opendir(dir.c_str());
    int leftovers = 0;
    for (struct dirent *e; d && (e = readdir(d));) leftovers += std::strstr(e->d_name, ".tmp-") != nullptr;
    if (d) closedir(d);
    CHECK(leftovers == 0);
}

// wl_image_read: any shape (not only 2:1), EXR bit for bit, a 1-channel file as grey RGB; refusals.
static void test_image_read(wl_context ctx)
{
    const unsigned w = 7, h = 5;
    std::vector<float> img = random_image(w, h, 11, 100.0f);
    img[4] = -2.5f; // kept as is: no negative clamping here
    std::string p = path("read.exr");
    CHECK_OK(ctx, wl_image_write(ctx, p.c_str(), img.data(), w, h, 0.0f));
    float *rgb = nullptr;
    unsigned rw = 0, rh = 0;
    CHECK_OK(ctx, wl_image_read(ctx, p.c_str(), &rgb, &rw, &rh));
    CHECK(rw == w && rh == h && rgb && std::memcmp(rgb, img.data(), img.size() * sizeof(float)) == 0);
    wl_image_free(rgb);
    std::vector<float> grey = {1, 2, 3, 4, 5, 6};
    std::string g = path("read-grey.exr");
    write_oiio(g, 3, 2, 1, grey);
    CHECK_OK(ctx, wl_image_read(ctx, g.c_str(), &rgb, &rw, &rh));
    CHECK(rw == 3 && rh == 2 && rgb && rgb[3 * 5] == 6 && rgb[3 * 5 + 1] == 6 && rgb[3 * 5 + 2] == 6);
    wl_image_free(rgb);
    wl_image_free(nullptr);
    std::string missing = path("no-such.exr");
    rgb = (float *)&rw; // must come back NULL
    CHECK_ERR(ctx, wl_image_read(ctx, missing.c_str(), &rgb, &rw, &rh), WL_ERROR_IO);
    CHECK(rgb == nullptr && contains(wl_last_error_message(ctx), missing));
    CHECK_ERR(ctx, wl_image_read(ctx, p.c_str(), nullptr, &rw, &rh), WL_ERROR_INVALID_ARGUMENT);
}

int main()
{
    char tmpl[] = "/tmp/wl-image-io-XXXXXX";
    const char *binary = getenv("WL_BINARY_DIR");
    std::string base = binary ? std::string(binary) + "/wl-image-io-XXXXXX" : tmpl;
    std::vector<char> buf(base.begin(), base.end());
    buf.push_back(0);
    if (!mkdtemp(buf.data())) {
        perror("mkdtemp");
        return 1;
    }
    dir = buf.data();
    wl_context ctx = wl_test_context();
    test_exr_round_trip(ctx);
    test_hdr_round_trip(ctx);
    test_png_round_trip(ctx);
    test_channels(ctx);
    test_refusals(ctx);
    test_writes(ctx);
    test_image_read(ctx);
    wl_context_release(ctx);
    if (!wl_test_failures) {
        std::string cmd = "rm -rf '" + dir + "'";
        if (system(cmd.c_str()) != 0) fprintf(stderr, "could not remove %s\n", dir.c_str());
    }
    return wl_test_finish("test_image_io");
}
