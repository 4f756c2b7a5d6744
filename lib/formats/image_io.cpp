// Image files through OpenImageIO: reading any format it knows as linear RGB, and writing
// linear EXR/HDR or tone-mapped sRGB PNG/JPEG atomically (temporary file, then rename).
// OIIO's own error text is always collected into our message, so it never prints itself.
#include <OpenImageIO/imageio.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "core/wl_internal.h"
#include "io/io.h"

namespace {

std::string lower_extension(const std::string &path)
{
    size_t slash = path.find_last_of('/'), dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    std::string ext = path.substr(dot + 1);
    for (char &c : ext) c = (char)std::tolower((unsigned char)c);
    return ext;
}

// OIIO keeps errors per object and per thread; an unread one could surface later, elsewhere.
std::string collect_errors(const std::string &object_errors)
{
    std::string msg = object_errors, global = OIIO::geterror();
    if (!global.empty()) msg += (msg.empty() ? "" : "; ") + global;
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
    return msg.empty() ? "unknown OpenImageIO error" : msg;
}

double srgb_to_linear(double x)
{
    return x <= 0.04045 ? x / 12.92 : std::pow((x + 0.055) / 1.055, 2.4);
}

double linear_to_srgb(double x)
{
    return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}

bool is_linear_name(const std::string &cs)
{
    std::string l = cs;
    for (char &c : l) c = (char)std::tolower((unsigned char)c);
    return l == "linear" || l == "scene_linear" || l == "lin_srgb" || l == "linear rec709" ||
           l == "lin_rec709";
}

// ---- Colour: an OpenEXR file's chromaticities into linear Rec. 709 / D65 ----------------------
// As Mitsuba 3 reads an EXR (src/core/bitmap.cpp, Bitmap::read_exr, v3.9.1): chromaticities
// within 1e-6 (sum of squared xy differences, in float) of Rec. 709 / D65 leave the pixels
// alone; those of CIE XYZ mark the image as XYZ, which Bitmap::convert turns into RGB with a
// fixed matrix; any others go through Imf::RGBtoXYZ(file, 1) * Imf::XYZtoRGB(Rec. 709, 1), a
// change of primaries through XYZ with no white-point adaptation, and the result is stored back
// in the file's pixel type. docs/CONVENTIONS.md, "Colour".

const float REC709_D65[8] = {0.6400f, 0.3300f, 0.3000f, 0.6000f, 0.1500f, 0.0600f, 0.3127f, 0.3290f};
const float CIE_XYZ[8] = {1.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 1.0f / 3.0f, 1.0f / 3.0f};
// Mitsuba's Bitmap::convert from XYZ to RGB (its blend weights, row-major).
const double XYZ_TO_REC709[9] = {3.240479, -1.537150, -0.498535, -0.969256, 1.875991,
                                 0.041556, 0.055648, -0.204043, 1.057311};

bool chroma_equal(const float *a, const float *b)
{
    float sum = 0.0f;
    for (int k = 0; k < 8; k += 2) {
        float dx = a[k] - b[k], dy = a[k + 1] - b[k + 1];
        sum += dx * dx + dy * dy;
    }
    return sum < 1e-6f;
}

bool invert3(const double m[9], double inv[9])
{
    double c00 = m[4] * m[8] - m[5] * m[7], c01 = m[5] * m[6] - m[3] * m[8],
           c02 = m[3] * m[7] - m[4] * m[6];
    double det = m[0] * c00 + m[1] * c01 + m[2] * c02;
    if (!(std::fabs(det) > 1e-12) || !std::isfinite(det)) return false;
    double d = 1.0 / det;
    inv[0] = c00 * d;
    inv[1] = (m[2] * m[7] - m[1] * m[8]) * d;
    inv[2] = (m[1] * m[5] - m[2] * m[4]) * d;
    inv[3] = c01 * d;
    inv[4] = (m[0] * m[8] - m[2] * m[6]) * d;
    inv[5] = (m[2] * m[3] - m[0] * m[5]) * d;
    inv[6] = c02 * d;
    inv[7] = (m[1] * m[6] - m[0] * m[7]) * d;
    inv[8] = (m[0] * m[4] - m[1] * m[3]) * d;
    return true;
}

// RGB -> XYZ of chromaticities c (column vectors, XYZ = N rgb), white (1, 1, 1) -> Y = 1: each
// primary's xyz scaled so that the three sum to the white point, as Imf::RGBtoXYZ.
bool rgb_to_xyz(const float *c, double n[9])
{
    double wx = c[6], wy = c[7];
    if (!(wy > 0) || !std::isfinite(wx)) return false;
    double white[3] = {wx / wy, 1.0, (1.0 - wx - wy) / wy}, p[9], pinv[9];
    for (int i = 0; i < 3; i++) {
        double x = c[2 * i], y = c[2 * i + 1];
        p[0 * 3 + i] = x;
        p[1 * 3 + i] = y;
        p[2 * 3 + i] = 1.0 - x - y;
    }
    if (!invert3(p, pinv)) return false;
    for (int i = 0; i < 3; i++) {
        double s = pinv[3 * i] * white[0] + pinv[3 * i + 1] * white[1] + pinv[3 * i + 2] * white[2];
        for (int r = 0; r < 3; r++) n[3 * r + i] = p[3 * r + i] * s;
    }
    for (int k = 0; k < 9; k++)
        if (!std::isfinite(n[k])) return false;
    return true;
}

// The matrix for a file's chromaticities; false when they are degenerate (no inverse).
bool chroma_matrix(const float *c, double m[9])
{
    double src[9], dst[9], dst_inv[9];
    if (!rgb_to_xyz(c, src) || !rgb_to_xyz(REC709_D65, dst) || !invert3(dst, dst_inv)) return false;
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            m[3 * r + k] = dst_inv[3 * r] * src[k] + dst_inv[3 * r + 1] * src[3 + k] +
                           dst_inv[3 * r + 2] * src[6 + k];
    return true;
}

} // namespace

extern "C" wl_result wl_image_read_rgb(wl_context ctx, const char *path, float **rgb,
                                       unsigned *width, unsigned *height, unsigned *channels)
{
    return wl_image_read_color(ctx, path, rgb, width, height, channels, nullptr);
}

extern "C" wl_result wl_image_read_color(wl_context ctx, const char *path, float **rgb,
                                         unsigned *width, unsigned *height, unsigned *channels,
                                         wl_image_color *color)
{
    if (!path || !rgb || !width || !height || !channels)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_image_read_rgb: NULL argument");
    *rgb = nullptr;
    struct stat st;
    if (stat(path, &st) != 0)
        return wl_fail(ctx, WL_ERROR_IO, "cannot open %s: %s", path, std::strerror(errno));
    if (S_ISDIR(st.st_mode)) return wl_fail(ctx, WL_ERROR_IO, "cannot read %s: it is a folder", path);

    auto in = OIIO::ImageInput::open(path);
    if (!in)
        return wl_fail(ctx, WL_ERROR_IO, "cannot read %s as an image: %s", path,
                       collect_errors("").c_str());
    const OIIO::ImageSpec spec = in->spec();
    int nch = spec.nchannels;
    if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1 || nch <= 0) {
        in->close();
        collect_errors(in->geterror());
        return wl_fail(ctx, WL_ERROR_BAD_DATA, "%s: unsupported image shape %dx%dx%d, %d channels",
                       path, spec.width, spec.height, spec.depth, nch);
    }
    if (nch > 4) {
        in->close();
        collect_errors(in->geterror());
        return wl_fail(ctx, WL_ERROR_BAD_DATA,
                       "%s has %d channels; expected 1 (grey), 2 (grey, alpha), 3 (RGB) or 4 (RGBA)",
                       path, nch);
    }
    size_t w = (size_t)spec.width, h = (size_t)spec.height;
    // A header is a few hundred bytes and can claim any size: refuse what would not fit before
    // OpenImageIO or we allocate for it (docs/RELIABILITY.md).
    if (w > WL_IMAGE_MAX_SIDE || h > WL_IMAGE_MAX_SIDE || w * h > WL_IMAGE_MAX_PIXELS) {
        in->close();
        collect_errors(in->geterror());
        return wl_fail(ctx, WL_ERROR_BAD_DATA,
                       "%s: its header claims %zux%zu pixels, more than this library reads (%u per "
                       "side, %u pixels in all)", path, w, h, (unsigned)WL_IMAGE_MAX_SIDE,
                       (unsigned)WL_IMAGE_MAX_PIXELS);
    }
    // Chromaticities: OpenEXR's attribute, which OIIO passes on as float[8]; only OpenEXR files
    // are read for it, and only RGB(A) pixels converted, as Mitsuba does.
    wl_image_color col;
    std::memset(&col, 0, sizeof col);
    for (int k = 0; k < 9; k++) col.matrix[k] = k % 4 == 0;
    const OIIO::ParamValue *chroma = spec.find_attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8));
    bool exr = std::strcmp(in->format_name(), "openexr") == 0;
    if (exr && chroma) {
        col.has_chromaticities = 1;
        std::memcpy(col.chromaticities, chroma->data(), sizeof col.chromaticities);
        if (nch >= 3 && !chroma_equal(col.chromaticities, REC709_D65)) {
            if (chroma_equal(col.chromaticities, CIE_XYZ)) {
                col.conversion = WL_COLOR_XYZ;
                std::memcpy(col.matrix, XYZ_TO_REC709, sizeof col.matrix);
            } else if (chroma_matrix(col.chromaticities, col.matrix)) {
                col.conversion = WL_COLOR_PRIMARIES;
            } else {
                in->close();
                collect_errors(in->geterror());
                const float *c = col.chromaticities;
                return wl_fail(ctx, WL_ERROR_BAD_DATA,
                               "%s: its chromaticities (red %g %g, green %g %g, blue %g %g, white "
                               "%g %g) define no RGB space (collinear primaries or white y = 0)",
                               path, c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]);
            }
        }
    }
    // Mitsuba stores pixels it converts while reading back in the file's type (half files are
    // rounded to half); an XYZ image is converted later, by the envmap's Bitmap::convert to float.
    bool half_pixels = col.conversion == WL_COLOR_PRIMARIES &&
                       spec.channelformat(0) == OIIO::TypeDesc::HALF;

    std::vector<float> buf;
    try {
        buf.resize(w * h * (size_t)nch);
    } catch (...) {
        in->close();
        collect_errors(in->geterror());
        return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory reading %s (%zux%zu)",
                       path, w, h);
    }
    bool ok = in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, buf.data());
    std::string errors = in->geterror();
    in->close();
    if (!ok)
        return wl_fail(ctx, WL_ERROR_IO, "cannot read the pixels of %s: %s", path,
                       collect_errors(errors).c_str());
    collect_errors(errors); // clear anything left behind by a successful read

    // 8- and 16-bit files are display-referred unless they say otherwise; float files are linear.
    std::string cs = spec.get_string_attribute("oiio:ColorSpace");
    bool integer = spec.format.is_floating_point() == false;
    bool decode = integer ? !is_linear_name(cs) : (cs == "sRGB");

    col.transfer = decode ? WL_TRANSFER_SRGB : WL_TRANSFER_LINEAR;

    float *out = (float *)std::malloc(w * h * 3 * sizeof(float));
    if (!out) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory reading %s", path);
    for (size_t p = 0; p < w * h; p++) {
        const float *src = &buf[p * (size_t)nch];
        for (int c = 0; c < 3; c++) {
            float x = src[nch >= 3 ? c : 0];
            out[p * 3 + c] = decode ? (float)srgb_to_linear(x) : x;
        }
    }
    if (col.conversion != WL_COLOR_NONE) {
        const double *m = col.matrix;
        for (size_t p = 0; p < w * h; p++) {
            float *px = out + p * 3;
            double r = px[0], g = px[1], b = px[2];
            for (int c = 0; c < 3; c++) {
                float y = (float)(m[3 * c] * r + m[3 * c + 1] * g + m[3 * c + 2] * b);
                px[c] = half_pixels ? wl_half_to_float(wl_half_from_float(y)) : y;
            }
        }
    }
    if (color) *color = col;
    *rgb = out;
    *width = (unsigned)w;
    *height = (unsigned)h;
    *channels = (unsigned)nch;
    return WL_OK;
}

extern "C" wl_result wl_image_read(wl_context ctx, const char *path, float **rgb_out,
                                   unsigned *width, unsigned *height)
{
    if (rgb_out) *rgb_out = nullptr;
    if (!path || !rgb_out || !width || !height)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_image_read: NULL argument");
    unsigned channels = 0;
    return wl_image_read_rgb(ctx, path, rgb_out, width, height, &channels);
}

extern "C" void wl_image_free(float *rgb) { std::free(rgb); }

extern "C" wl_result wl_image_write(wl_context ctx, const char *path, const float *rgb,
                                    unsigned width, unsigned height, float exposure)
{
    if (!path || !rgb) return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_image_write: NULL argument");
    if (width == 0 || height == 0)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_image_write: %s: empty image %ux%u",
                       path, width, height);
    if (!std::isfinite(exposure))
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT, "wl_image_write: exposure is not finite");
    std::string ext = lower_extension(path);
    bool hdr = ext == "exr" || ext == "hdr";
    bool ldr = ext == "png" || ext == "jpg" || ext == "jpeg";
    if (!hdr && !ldr)
        return wl_fail(ctx, WL_ERROR_INVALID_ARGUMENT,
                       "cannot write %s: unsupported extension (use .exr, .hdr, .png or .jpg)", path);

    // The writer is chosen by the final name; pixels go to a sibling temporary file so that a
    // reader never sees a partial image and a failed write leaves the old file in place.
    auto out = OIIO::ImageOutput::create(path);
    if (!out)
        return wl_fail(ctx, WL_ERROR_IO, "cannot write %s: %s", path, collect_errors("").c_str());
    char *tmp_name = wl_atomic_temp_name(path);
    if (!tmp_name) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "cannot write %s: out of host memory", path);
    std::string tmp = tmp_name;
    free(tmp_name);

    size_t count = (size_t)width * height * 3;
    std::vector<unsigned char> bytes;
    OIIO::ImageSpec spec((int)width, (int)height, 3, hdr ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
    if (ldr) {
        double gain = std::exp2((double)exposure);
        bytes.resize(count);
        for (size_t k = 0; k < count; k++) {
            double x = (double)rgb[k] * gain;
            x = std::isnan(x) ? 0.0 : std::min(1.0, std::max(0.0, x));
            bytes[k] = (unsigned char)std::lround(255.0 * linear_to_srgb(x));
        }
        spec.attribute("oiio:ColorSpace", "sRGB");
        if (ext != "png") spec.attribute("CompressionQuality", 95);
    } else {
        spec.attribute("oiio:ColorSpace", "Linear");
    }

    bool ok = out->open(tmp, spec);
    if (ok)
        ok = ldr ? out->write_image(OIIO::TypeDesc::UINT8, bytes.data())
                 : out->write_image(OIIO::TypeDesc::FLOAT, rgb);
    if (!out->close()) ok = false;
    std::string errors = out->geterror();
    out.reset();
    if (!ok) {
        std::remove(tmp.c_str());
        return wl_fail(ctx, WL_ERROR_IO, "cannot write %s: %s", path, collect_errors(errors).c_str());
    }
    collect_errors(errors);
    wl_io_error e;
    if (wl_atomic_publish(tmp.c_str(), path, &e) != WL_OK) return wl_fail(ctx, e.code, "%s", e.message);
    return WL_OK;
}
