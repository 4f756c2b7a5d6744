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

} // namespace

extern "C" wl_result wl_image_read_rgb(wl_context ctx, const char *path, float **rgb,
                                       unsigned *width, unsigned *height, unsigned *channels)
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

    float *out = (float *)std::malloc(w * h * 3 * sizeof(float));
    if (!out) return wl_fail(ctx, WL_ERROR_OUT_OF_MEMORY, "out of host memory reading %s", path);
    for (size_t p = 0; p < w * h; p++) {
        const float *src = &buf[p * (size_t)nch];
        for (int c = 0; c < 3; c++) {
            float x = src[nch >= 3 ? c : 0];
            out[p * 3 + c] = decode ? (float)srgb_to_linear(x) : x;
        }
    }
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
