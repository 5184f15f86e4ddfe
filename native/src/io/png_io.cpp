// PNG preview writer and test reader on libpng's simplified API (png_image): errors come back in
// png_image.message, so there is no setjmp/longjmp to cross C++ frames.
#include "io/png_io.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/error.h"
#include "io/atomic_file.h"
#include "io/exr_io.h"

namespace hs::io {
namespace {

std::string quoted(const std::string& path) { return "'" + path + "'"; }

// Every message names the function and the file: "write_exr: '/out/a.exr': duplicate channel 'R'".
[[noreturn]] void fail_at(Status status, const char* function, const std::string& path,
                          const std::string& what) {
  fail(status, std::string(function) + ": " + quoted(path) + ": " + what);
}

// Frees libpng's state on every exit path (png_image_free is a no-op once libpng freed it).
struct PngImageGuard {
  png_image* image;
  ~PngImageGuard() { png_image_free(image); }
};

// [0, 1] -> 0..255, rounding to nearest; NaN -> 0 (std::clamp would pass NaN through).
uint8_t to_8bit(float value) {
  if (!(value > 0.0f)) return 0;
  return uint8_t(std::lround(std::min(value, 1.0f) * 255.0f));
}

}  // namespace

float srgb_oetf(float linear) {
  if (linear <= 0.0031308f) return 12.92f * linear;
  return 1.055f * std::pow(linear, 1.0f / 2.4f) - 0.055f;
}

void write_png_preview(const std::string& path, int width, int height, const float* rgba_linear_premultiplied,
                       float exposure) {
  constexpr const char* kFn = "write_png_preview";
  if (rgba_linear_premultiplied == nullptr) {
    fail_at(Status::InvalidArgument, kFn, path, "pixels are null");
  }
  if (width < 1 || width > kMaxImageDimension || height < 1 || height > kMaxImageDimension) {
    fail_at(Status::InvalidArgument, kFn, path,
            "size " + std::to_string(width) + " x " + std::to_string(height) + " outside [1, " +
                std::to_string(kMaxImageDimension) + "]");
  }
  if (!std::isfinite(exposure)) {
    fail_at(Status::InvalidArgument, kFn, path, "exposure is not finite");
  }
  const float scale = std::exp2(exposure);
  const size_t pixels = size_t(width) * size_t(height);
  std::vector<uint8_t> encoded(pixels * 4);
  for (size_t i = 0; i < pixels; ++i) {
    const float* in = rgba_linear_premultiplied + 4 * i;
    uint8_t* out = encoded.data() + 4 * i;
    const float alpha = in[3] > 0.0f ? std::min(in[3], 1.0f) : 0.0f;  // NaN -> 0
    for (int c = 0; c < 3; ++c) {
      // PNG stores straight alpha: divide out the coverage before the non-linear OETF, otherwise
      // partly covered pixels would come out too dark. Zero alpha has no colour to recover.
      const float straight = alpha > 0.0f ? in[c] * scale / alpha : 0.0f;
      out[c] = to_8bit(srgb_oetf(straight));
    }
    out[3] = to_8bit(alpha);
  }

  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = png_uint_32(width);
  image.height = png_uint_32(height);
  image.format = PNG_FORMAT_RGBA;  // 8-bit sRGB, straight alpha; libpng adds an sRGB chunk
  PngImageGuard guard{&image};
  // Encoded in memory, then written as a temporary file renamed into place (io/atomic_file.h).
  png_alloc_size_t size = 0;
  if (png_image_write_get_memory_size(image, size, 0, encoded.data(), 0, nullptr) == 0) {
    fail(Status::Io, std::string(kFn) + ": cannot encode " + quoted(path) + ": " + image.message);
  }
  std::vector<uint8_t> file(size);
  if (png_image_write_to_memory(&image, file.data(), &size, 0, encoded.data(), 0, nullptr) == 0) {
    fail(Status::Io, std::string(kFn) + ": cannot encode " + quoted(path) + ": " + image.message);
  }
  write_file_atomically(kFn, path, file.data(), size);
}

std::vector<uint8_t> read_png_rgba8(const std::string& path, int* width, int* height) {
  constexpr const char* kFn = "read_png_rgba8";
  if (width == nullptr || height == nullptr) {
    fail_at(Status::InvalidArgument, kFn, path, "width or height pointer is null");
  }
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  PngImageGuard guard{&image};
  if (png_image_begin_read_from_file(&image, path.c_str()) == 0) {
    fail(Status::Io, std::string(kFn) + ": cannot read " + quoted(path) + ": " + image.message);
  }
  // Refused before allocating: the header alone could ask for gigabytes.
  if (image.width > png_uint_32(kMaxImageDimension) || image.height > png_uint_32(kMaxImageDimension)) {
    fail_at(Status::Io, kFn, path,
            "size " + std::to_string(image.width) + " x " + std::to_string(image.height) + " larger than " +
                std::to_string(kMaxImageDimension));
  }
  image.format = PNG_FORMAT_RGBA;
  // Sized in size_t: PNG_IMAGE_SIZE multiplies in 32 bits and wraps above 4 GiB (libpng itself
  // then refuses the read as too large instead of overrunning).
  std::vector<uint8_t> pixels(size_t(image.width) * size_t(image.height) * 4);
  if (png_image_finish_read(&image, nullptr, pixels.data(), 0, nullptr) == 0) {
    fail(Status::Io, std::string(kFn) + ": cannot read " + quoted(path) + ": " + image.message);
  }
  *width = int(image.width);
  *height = int(image.height);
  return pixels;
}

}  // namespace hs::io
