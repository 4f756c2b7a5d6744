// exr_compare: the image checks of the end-to-end tests (tests/e2e.cmake), with OpenImageIO so
// the core e2e tests need no Python.
//
//   exr_compare diff A.exr B.exr [--scale-a S] [--rotate-a] [--blur R] [--crop x0 y0 x1 y1]
//                    [--max-rel-l2 X] [--max-mean-rel X] [--max-abs X]
//       Compares A against B (B is the yardstick) over the crop (default: the whole image):
//       rel_l2 = ||A - B||_2 / ||B||_2 over all pixels and channels, max_abs, the per-channel
//       means and mean_rel = max_c |mean_A,c - mean_B,c| / mean_B,c. --blur R box-blurs both
//       images with a (2R+1)^2 window (clamped at the border) first. --scale-a multiplies A and
//       --rotate-a turns A by 90 degrees (square images): deliberate errors, to show a check
//       can fail. Prints one line "rel_l2=... max_abs=... mean_rel=... mean_a=r,g,b
//       mean_b=r,g,b" and exits 1 if a given bound is exceeded.
//   exr_compare const A.exr R G B TOL [--crop x0 y0 x1 y1]
//       Every pixel of the crop equals (R, G, B) within TOL (absolute). Prints the worst pixel.
//   exr_compare write-const OUT.exr W H R G B
//       Writes a constant W x H RGB float image (a constant lat-long environment).
#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

using namespace OIIO;

namespace {

struct Image {
    int w = 0, h = 0;
    std::vector<double> px;  // RGB
    double &at(int x, int y, int c) { return px[(static_cast<size_t>(y) * w + x) * 3 + c]; }
    double at(int x, int y, int c) const { return px[(static_cast<size_t>(y) * w + x) * 3 + c]; }
};

bool read_rgb(const std::string &path, Image &img)
{
    auto in = ImageInput::open(path);
    if (!in) {
        std::fprintf(stderr, "exr_compare: cannot open %s: %s\n", path.c_str(), OIIO::geterror().c_str());
        return false;
    }
    const ImageSpec &spec = in->spec();
    int ch = spec.nchannels;
    if (ch < 3) {
        std::fprintf(stderr, "exr_compare: %s has %d channels, need RGB\n", path.c_str(), ch);
        return false;
    }
    std::vector<float> buf(static_cast<size_t>(spec.width) * spec.height * ch);
    if (!in->read_image(0, 0, 0, ch, TypeDesc::FLOAT, buf.data())) {
        std::fprintf(stderr, "exr_compare: reading %s: %s\n", path.c_str(), in->geterror().c_str());
        return false;
    }
    in->close();
    img.w = spec.width;
    img.h = spec.height;
    img.px.resize(static_cast<size_t>(img.w) * img.h * 3);
    for (size_t p = 0; p < static_cast<size_t>(img.w) * img.h; p++)
        for (int c = 0; c < 3; c++) img.px[p * 3 + c] = buf[p * ch + c];
    return true;
}

Image blur(const Image &a, int r)
{
    Image o = a;
    for (int y = 0; y < a.h; y++)
        for (int x = 0; x < a.w; x++)
            for (int c = 0; c < 3; c++) {
                double s = 0;
                int n = 0;
                for (int yy = std::max(0, y - r); yy <= std::min(a.h - 1, y + r); yy++)
                    for (int xx = std::max(0, x - r); xx <= std::min(a.w - 1, x + r); xx++) {
                        s += a.at(xx, yy, c);
                        n++;
                    }
                o.at(x, y, c) = s / n;
            }
    return o;
}

bool parse_double(const char *s, double &v)
{
    char *end = nullptr;
    v = std::strtod(s, &end);
    return end != s && *end == 0 && std::isfinite(v);
}

int usage()
{
    std::fprintf(stderr,
                 "usage: exr_compare diff A.exr B.exr [--scale-a S] [--rotate-a] [--blur R] "
                 "[--crop x0 y0 x1 y1] [--max-rel-l2 X] [--max-mean-rel X] [--max-abs X]\n"
                 "       exr_compare const A.exr R G B TOL [--crop x0 y0 x1 y1]\n"
                 "       exr_compare write-const OUT.exr W H R G B\n");
    return 2;
}

// Parses "--crop x0 y0 x1 y1" at argv[i]; x1, y1 exclusive.
bool parse_crop(int argc, char **argv, int &i, int crop[4])
{
    if (i + 4 >= argc) return false;
    for (int k = 0; k < 4; k++) {
        double v;
        if (!parse_double(argv[i + 1 + k], v)) return false;
        crop[k] = static_cast<int>(v);
    }
    i += 4;
    return true;
}

bool check_crop(const Image &a, const int crop[4])
{
    if (crop[0] < 0 || crop[1] < 0 || crop[2] > a.w || crop[3] > a.h || crop[0] >= crop[2] ||
        crop[1] >= crop[3]) {
        std::fprintf(stderr, "exr_compare: crop %d %d %d %d outside the %dx%d image\n", crop[0],
                     crop[1], crop[2], crop[3], a.w, a.h);
        return false;
    }
    return true;
}

int cmd_diff(int argc, char **argv)
{
    if (argc < 4) return usage();
    Image a, b;
    if (!read_rgb(argv[2], a) || !read_rgb(argv[3], b)) return 1;
    if (a.w != b.w || a.h != b.h) {
        std::fprintf(stderr, "exr_compare: %s is %dx%d, %s is %dx%d\n", argv[2], a.w, a.h, argv[3],
                     b.w, b.h);
        return 1;
    }
    double scale_a = 1, max_rel = -1, max_mean = -1, max_abs = -1, r = 0;
    int rotate = 0, crop[4] = {0, 0, a.w, a.h};
    for (int i = 4; i < argc; i++) {
        const char *o = argv[i];
        double *dst = !std::strcmp(o, "--scale-a")       ? &scale_a
                      : !std::strcmp(o, "--max-rel-l2")  ? &max_rel
                      : !std::strcmp(o, "--max-mean-rel") ? &max_mean
                      : !std::strcmp(o, "--max-abs")     ? &max_abs
                      : !std::strcmp(o, "--blur")        ? &r
                                                         : nullptr;
        if (dst) {
            if (i + 1 >= argc || !parse_double(argv[++i], *dst)) return usage();
        } else if (!std::strcmp(o, "--rotate-a")) {
            rotate = 1;
        } else if (!std::strcmp(o, "--crop")) {
            if (!parse_crop(argc, argv, i, crop)) return usage();
        } else {
            return usage();
        }
    }
    if (!check_crop(a, crop)) return 1;
    if (rotate) {
        if (a.w != a.h) {
            std::fprintf(stderr, "exr_compare: --rotate-a needs a square image\n");
            return 1;
        }
        Image t = a;
        for (int y = 0; y < a.h; y++)
            for (int x = 0; x < a.w; x++)
                for (int c = 0; c < 3; c++) t.at(a.h - 1 - y, x, c) = a.at(x, y, c);
        a = t;
    }
    for (double &v : a.px) v *= scale_a;
    if (r > 0) {
        a = blur(a, static_cast<int>(r));
        b = blur(b, static_cast<int>(r));
    }
    double num = 0, den = 0, mabs = 0, ma[3] = {0, 0, 0}, mb[3] = {0, 0, 0};
    size_t n = 0;
    for (int y = crop[1]; y < crop[3]; y++)
        for (int x = crop[0]; x < crop[2]; x++, n++)
            for (int c = 0; c < 3; c++) {
                double va = a.at(x, y, c), vb = b.at(x, y, c), d = va - vb;
                num += d * d;
                den += vb * vb;
                mabs = std::max(mabs, std::fabs(d));
                if (!std::isfinite(va)) mabs = INFINITY;
                ma[c] += va;
                mb[c] += vb;
            }
    double mrel = 0;
    for (int c = 0; c < 3; c++) {
        ma[c] /= n;
        mb[c] /= n;
        mrel = std::max(mrel, mb[c] > 0 ? std::fabs(ma[c] - mb[c]) / mb[c] : std::fabs(ma[c]));
    }
    double rel = den > 0 ? std::sqrt(num / den) : std::sqrt(num);
    if (!std::isfinite(mabs)) rel = mrel = INFINITY;
    std::printf("rel_l2=%.6g max_abs=%.6g mean_rel=%.6g mean_a=%.6g,%.6g,%.6g mean_b=%.6g,%.6g,%.6g\n",
                rel, mabs, mrel, ma[0], ma[1], ma[2], mb[0], mb[1], mb[2]);
    int fail = 0;
    if (max_rel >= 0 && !(rel <= max_rel))
        std::printf("FAIL: rel_l2 %.6g > %.6g\n", rel, max_rel), fail = 1;
    if (max_mean >= 0 && !(mrel <= max_mean))
        std::printf("FAIL: mean_rel %.6g > %.6g\n", mrel, max_mean), fail = 1;
    if (max_abs >= 0 && !(mabs <= max_abs))
        std::printf("FAIL: max_abs %.6g > %.6g\n", mabs, max_abs), fail = 1;
    return fail;
}

int cmd_const(int argc, char **argv)
{
    if (argc < 7) return usage();
    Image a;
    double v[3], tol;
    if (!parse_double(argv[3], v[0]) || !parse_double(argv[4], v[1]) || !parse_double(argv[5], v[2]) ||
        !parse_double(argv[6], tol))
        return usage();
    if (!read_rgb(argv[2], a)) return 1;
    int crop[4] = {0, 0, a.w, a.h};
    for (int i = 7; i < argc; i++) {
        if (!std::strcmp(argv[i], "--crop")) {
            if (!parse_crop(argc, argv, i, crop)) return usage();
        } else {
            return usage();
        }
    }
    if (!check_crop(a, crop)) return 1;
    double worst = -1;
    int wx = 0, wy = 0, wc = 0;
    for (int y = crop[1]; y < crop[3]; y++)
        for (int x = crop[0]; x < crop[2]; x++)
            for (int c = 0; c < 3; c++) {
                double d = std::fabs(a.at(x, y, c) - v[c]);
                if (!(d <= worst)) worst = std::isfinite(d) ? d : INFINITY, wx = x, wy = y, wc = c;
            }
    std::printf("const: worst |pixel - (%g, %g, %g)| = %.6g at (%d, %d) channel %d (value %.8g), "
                "tolerance %g\n",
                v[0], v[1], v[2], worst, wx, wy, wc, a.at(wx, wy, wc), tol);
    if (!(worst <= tol)) {
        std::printf("FAIL: outside the tolerance\n");
        return 1;
    }
    return 0;
}

int cmd_write_const(int argc, char **argv)
{
    if (argc != 8) return usage();
    double w, h, v[3];
    if (!parse_double(argv[3], w) || !parse_double(argv[4], h) || !parse_double(argv[5], v[0]) ||
        !parse_double(argv[6], v[1]) || !parse_double(argv[7], v[2]) || w < 1 || h < 1)
        return usage();
    int iw = static_cast<int>(w), ih = static_cast<int>(h);
    std::vector<float> px(static_cast<size_t>(iw) * ih * 3);
    for (size_t i = 0; i < px.size(); i++) px[i] = static_cast<float>(v[i % 3]);
    auto out = ImageOutput::create(argv[2]);
    ImageSpec spec(iw, ih, 3, TypeDesc::FLOAT);
    if (!out || !out->open(argv[2], spec) || !out->write_image(TypeDesc::FLOAT, px.data()) ||
        !out->close()) {
        std::fprintf(stderr, "exr_compare: cannot write %s: %s\n", argv[2],
                     out ? out->geterror().c_str() : OIIO::geterror().c_str());
        return 1;
    }
    return 0;
}

}  // namespace

int main(int argc, char **argv)
{
    if (argc < 2) return usage();
    if (!std::strcmp(argv[1], "diff")) return cmd_diff(argc, argv);
    if (!std::strcmp(argv[1], "const")) return cmd_const(argc, argv);
    if (!std::strcmp(argv[1], "write-const")) return cmd_write_const(argc, argv);
    return usage();
}
