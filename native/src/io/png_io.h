// 8-bit PNG previews of linear renders. png_io.cpp is the only file that includes png.h; it uses
// libpng's simplified API, which reports errors in png_image.message instead of longjmp.
//
// Errors (all hs::Error):
//   Status::InvalidArgument null pointer, size outside [1, 65536], non-finite exposure
//   Status::Io              file cannot be written, or is missing or not a readable PNG (the
//                           message has the path and libpng's message)
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace hs::io {

// The sRGB opto-electronic transfer function (IEC 61966-2-1), linear -> encoded:
// 12.92 x for x <= 0.0031308, else 1.055 x^(1/2.4) - 0.055. Not clamped; NaN stays NaN.
float srgb_oetf(float linear);

// Writes an 8-bit RGBA PNG (tagged sRGB) from `width * height * 4` floats of linear,
// premultiplied RGBA, row 0 = top. Per pixel: colour is scaled by 2^exposure, un-premultiplied
// (alpha <= 0 gives black), encoded with srgb_oetf, clamped to [0, 1] and rounded to 8 bits;
// alpha is clamped and rounded. NaN values preview as 0 so a bad pixel does not stop the preview.
void write_png_preview(const std::string& path, int width, int height, const float* rgba_linear_premultiplied,
                       float exposure = 0.0f);

// Reads a PNG as 8-bit RGBA (RGB and grey expand with alpha 255); mainly for tests.
std::vector<uint8_t> read_png_rgba8(const std::string& path, int* width, int* height);

}  // namespace hs::io
