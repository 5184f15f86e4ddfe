// Tests for the EXR (flat and deep) and PNG writers and readers: round trips through real files
// under HS_TEST_TMP_DIR, argument validation, and damaged files, which must end in hs::Error.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/error.h"
#include "io/exr_io.h"
#include "io/png_io.h"

namespace {

namespace fs = std::filesystem;
using hs::Status;
using hs::io::DeepImage;
using hs::io::ExrAttribute;
using hs::io::FlatImage;
using hs::io::ImageChannel;

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A file name unique to the running test, <tmp>/image_io/<Suite>.<Test>.<suffix>, with whatever
// an earlier run left there removed.
std::string temp_path(const std::string& suffix) {
  const fs::path dir = fs::path(HS_TEST_TMP_DIR) / "image_io";
  fs::create_directories(dir);
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path path = dir / (std::string(info->test_suite_name()) + "." + info->name() + "." + suffix);
  fs::remove_all(path);
  return path.string();
}

// Runs `action`, expects an hs::Error with `status`, returns its message ("" if none was thrown).
std::string expect_error(const std::function<void()>& action, Status status) {
  try {
    action();
  } catch (const hs::Error& e) {
    EXPECT_EQ(int(e.status()), int(status)) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected hs::Error, got another exception: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected hs::Error, nothing was thrown";
  return "";
}

uint32_t bits(float value) {
  uint32_t b;
  std::memcpy(&b, &value, sizeof b);
  return b;
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<char>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_bytes(const std::string& path, const char* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data, std::streamsize(size));
  ASSERT_TRUE(out.good()) << path;
}

const ImageChannel* find_channel(const FlatImage& image, const std::string& name) {
  for (const ImageChannel& channel : image.channels) {
    if (channel.name == name) return &channel;
  }
  return nullptr;
}

std::map<std::string, std::variant<std::string, double, int>> attribute_map(
    const std::vector<ExrAttribute>& list) {
  std::map<std::string, std::variant<std::string, double, int>> map;
  for (const ExrAttribute& attribute : list) map[attribute.name] = attribute.value;
  return map;
}

// A width x height image whose channel `c` holds a distinct, non-trivial value at every pixel.
FlatImage make_image(int width, int height, const std::vector<std::string>& names) {
  FlatImage image;
  image.width = width;
  image.height = height;
  for (size_t c = 0; c < names.size(); ++c) {
    ImageChannel channel{names[c], std::vector<float>(size_t(width) * size_t(height))};
    for (size_t i = 0; i < channel.pixels.size(); ++i) {
      channel.pixels[i] = 0.1f + float(i) * 0.37f + float(c) * 1.5f;
    }
    image.channels.push_back(std::move(channel));
  }
  return image;
}

// Every read channel equals the written one bit for bit.
void expect_same_channels(const FlatImage& written, const FlatImage& read) {
  ASSERT_EQ(read.width, written.width);
  ASSERT_EQ(read.height, written.height);
  ASSERT_EQ(read.channels.size(), written.channels.size());
  for (const ImageChannel& channel : written.channels) {
    const ImageChannel* back = find_channel(read, channel.name);
    ASSERT_NE(back, nullptr) << channel.name;
    ASSERT_EQ(back->pixels.size(), channel.pixels.size());
    for (size_t i = 0; i < channel.pixels.size(); ++i) {
      ASSERT_EQ(bits(back->pixels[i]), bits(channel.pixels[i])) << channel.name << " pixel " << i;
    }
  }
}

// Given a valid file, checks that reading every shorter prefix of it fails with Io.
void expect_truncations_fail(const std::string& path, const std::function<void(const std::string&)>& read) {
  const std::vector<char> bytes = read_bytes(path);
  ASSERT_GT(bytes.size(), 100u);
  const std::string cut = path + ".cut";
  write_bytes(cut, bytes.data(), bytes.size());
  // Every length (the files are a few kB), so a cut falls inside each header field, the offset
  // table and each chunk. Shrinking one copy in place is a metadata change, not a rewrite.
  for (size_t length = bytes.size(); length-- > 0;) {
    fs::resize_file(cut, length);
    const std::string message = expect_error([&] { read(cut); }, Status::Io);
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << "at length " << length << " of " << bytes.size();
      return;
    }
    EXPECT_NE(message.find(cut), std::string::npos) << message;
  }
}

// Overwrites `count` bytes from `offset` with `value` and checks the read fails with Io.
void expect_corruption_fails(const std::string& path, size_t offset, size_t count, char value,
                             const std::function<void(const std::string&)>& read) {
  std::vector<char> bytes = read_bytes(path);
  ASSERT_LE(offset + count, bytes.size());
  std::fill(bytes.begin() + std::ptrdiff_t(offset), bytes.begin() + std::ptrdiff_t(offset + count), value);
  const std::string bad = path + ".bad";
  write_bytes(bad, bytes.data(), bytes.size());
  expect_error([&] { read(bad); }, Status::Io);
}

// ---------------------------------------------------------------------------------------------
// Flat EXR

TEST(ExrIo, FloatChannelsRoundTripBitExact) {
  FlatImage image = make_image(5, 3, {"R", "G", "B", "A", "Z", "HairAlpha", "HairVisibility"});
  // Values FLOAT must keep exactly: negative, subnormal, tiny, huge, signed zero.
  std::vector<float>& r = image.channels[0].pixels;
  r[0] = -0.0f;
  r[1] = std::numeric_limits<float>::denorm_min();
  r[2] = std::numeric_limits<float>::min();
  r[3] = std::numeric_limits<float>::max();
  r[4] = -123456.789f;
  r[5] = 1.0f / 3.0f;
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, image);
  expect_same_channels(image, hs::io::read_exr(path));
}

TEST(ExrIo, HalfChannelsWithinHalfPrecision) {
  FlatImage image = make_image(6, 4, {"R", "G", "B", "A", "Z"});
  for (size_t i = 0; i < image.channels[1].pixels.size(); ++i) {
    image.channels[1].pixels[i] = 1e-4f * std::pow(1.7f, float(i));  // spans 1e-4 .. ~2e1
  }
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, image, {"R", "G", "B", "A"});
  const FlatImage read = hs::io::read_exr(path);
  ASSERT_EQ(read.channels.size(), image.channels.size());
  for (const ImageChannel& channel : image.channels) {
    const ImageChannel* back = find_channel(read, channel.name);
    ASSERT_NE(back, nullptr) << channel.name;
    for (size_t i = 0; i < channel.pixels.size(); ++i) {
      if (channel.name == "Z") {
        EXPECT_EQ(bits(back->pixels[i]), bits(channel.pixels[i])) << "FLOAT channel Z is exact";
      } else {
        // Half keeps 11 significant bits (10 stored + the implicit one); rounding to nearest errs
        // by at most 2^-11 = 4.9e-4 relative for values in its normal range (>= 6.1e-5, all
        // values here), so 1e-3 holds with a factor of two to spare.
        EXPECT_NEAR(back->pixels[i], channel.pixels[i], 1e-3f * std::abs(channel.pixels[i]))
            << channel.name << " pixel " << i;
      }
    }
  }
  // Stored as half indeed: 1/3 comes back as the nearest half, 1365/4096, not the float.
  image = make_image(1, 1, {"H"});
  image.channels[0].pixels[0] = 1.0f / 3.0f;
  hs::io::write_exr(path, image, {"H"});
  EXPECT_EQ(hs::io::read_exr(path).channels[0].pixels[0], 1365.0f / 4096.0f);
}

TEST(ExrIo, AttributesOfEachTypeRoundTrip) {
  FlatImage image = make_image(2, 2, {"R"});
  image.attributes = {{"hs:method", std::string("deep_opacity_maps")},
                      {"hs:empty", std::string()},
                      {"hs:exposure", 0.1},  // not representable in float: catches a float detour
                      {"hs:tiny", 1e-300},
                      {"hs:layers", 16},
                      {"hs:negative", -2147483647 - 1},
                      {"comments", std::string("rendered by hairshadow")}};
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, image);
  const FlatImage read = hs::io::read_exr(path);
  // The reserved header fields (dataWindow, pixelAspectRatio, ...) are not reported, so the
  // attributes read back are exactly those written.
  EXPECT_EQ(attribute_map(read.attributes), attribute_map(image.attributes));
}

TEST(ExrIo, NanAndInfPixelsRoundTrip) {
  FlatImage image = make_image(4, 1, {"F", "H"});
  for (ImageChannel& channel : image.channels) channel.pixels = {kNan, kInf, -kInf, 1.0f};
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, image, {"H"});
  const FlatImage read = hs::io::read_exr(path);
  const ImageChannel* f = find_channel(read, "F");
  const ImageChannel* h = find_channel(read, "H");
  ASSERT_NE(f, nullptr);
  ASSERT_NE(h, nullptr);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(bits(f->pixels[i]), bits(image.channels[0].pixels[i])) << i;
  EXPECT_TRUE(std::isnan(h->pixels[0]));
  EXPECT_EQ(h->pixels[1], kInf);
  EXPECT_EQ(h->pixels[2], -kInf);
  EXPECT_EQ(h->pixels[3], 1.0f);
}

TEST(ExrIo, OnePixelImage) {
  const FlatImage image = make_image(1, 1, {"R", "G", "B", "A"});
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, image);
  expect_same_channels(image, hs::io::read_exr(path));
}

TEST(ExrIo, NonSquareImagesKeepRowMajorLayout) {
  for (const auto& [width, height] : std::vector<std::pair<int, int>>{{7, 2}, {2, 7}, {33, 17}}) {
    FlatImage image = make_image(width, height, {"Y"});
    for (size_t i = 0; i < image.channels[0].pixels.size(); ++i) image.channels[0].pixels[i] = float(i);
    const std::string path = temp_path(std::to_string(width) + "x" + std::to_string(height) + ".exr");
    hs::io::write_exr(path, image);
    const FlatImage read = hs::io::read_exr(path);
    expect_same_channels(image, read);
    // Pixel (x, y) is at y * width + x in both, so neither transposed nor flipped.
    EXPECT_EQ(read.channels[0].pixels[size_t(width) * size_t(height - 1)], float(width * (height - 1)));
  }
}

TEST(ExrIo, InvalidImagesAreRejected) {
  const std::string path = temp_path("exr");
  const auto rejected = [&](const FlatImage& image, const std::vector<std::string>& halves = {}) {
    expect_error([&] { hs::io::write_exr(path, image, halves); }, Status::InvalidArgument);
    EXPECT_FALSE(fs::exists(path)) << "nothing is written for an invalid image";
  };
  FlatImage image = make_image(3, 2, {"R", "G"});
  image.channels[1].pixels.pop_back();
  rejected(image);  // mismatched channel size

  image = make_image(3, 2, {"R", "R"});
  rejected(image);  // duplicate names

  image = make_image(3, 2, {"R", ""});
  rejected(image);  // empty name

  image = make_image(3, 2, {"R", std::string(300, 'x')});
  rejected(image);  // longer than EXR's 255-character names

  image = make_image(3, 2, {"R"});
  image.width = 0;
  image.channels[0].pixels.clear();
  rejected(image);  // zero width

  image = make_image(3, 2, {"R"});
  image.height = -2;
  rejected(image);

  image = make_image(1, 1, {"R"});
  image.width = hs::io::kMaxImageDimension + 1;
  rejected(image);  // too wide (checked before the pixel count)

  image = make_image(3, 2, {});
  rejected(image);  // no channels

  rejected(make_image(3, 2, {"R"}), {"G"});  // half channel that does not exist

  image = make_image(3, 2, {"R"});
  image.attributes = {{"dataWindow", 1}};
  rejected(image);  // reserved attribute name

  image.attributes = {{"a", 1}, {"a", 2.0}};
  rejected(image);  // duplicate attribute

  image.attributes = {{"", 1}};
  rejected(image);  // empty attribute name
}

TEST(ExrIo, UnwritablePathIsIo) {
  const FlatImage image = make_image(2, 2, {"R"});
  const std::string missing_dir = temp_path("no_such_dir") + "/image.exr";
  std::string message = expect_error([&] { hs::io::write_exr(missing_dir, image); }, Status::Io);
  EXPECT_NE(message.find(missing_dir), std::string::npos) << message;

  const std::string directory = temp_path("dir");
  fs::create_directories(directory);
  message = expect_error([&] { hs::io::write_exr(directory, image); }, Status::Io);
  EXPECT_NE(message.find(directory), std::string::npos) << message;
}

TEST(ExrIo, MissingFileIsIo) {
  const std::string path = temp_path("missing.exr");
  fs::remove(path);
  const std::string message = expect_error([&] { hs::io::read_exr(path); }, Status::Io);
  EXPECT_NE(message.find(path), std::string::npos) << message;
}

TEST(ExrIo, TruncatedFileIsIo) {
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, make_image(9, 40, {"R", "G", "B", "A"}), {"A"});  // 3 ZIP blocks of 16 rows
  expect_truncations_fail(path, [](const std::string& p) { hs::io::read_exr(p); });
}

TEST(ExrIo, CorruptFileIsIo) {
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, make_image(9, 40, {"R", "G", "B", "A"}));
  const auto read = [](const std::string& p) { hs::io::read_exr(p); };
  const size_t size = read_bytes(path).size();
  expect_corruption_fails(path, 0, 4, 'x', read);  // magic number
  // The last 64 bytes are compressed pixel data of the last block: zlib rejects them.
  expect_corruption_fails(path, size - 64, 64, char(0xA5), read);
  const std::string text = temp_path("txt");
  write_bytes(text, "not an image at all, just some text", 35);
  expect_error([&] { hs::io::read_exr(text); }, Status::Io);
}

TEST(ExrIo, DeepFileIsNotReadAsFlat) {
  DeepImage deep;
  deep.width = deep.height = 1;
  deep.sample_offsets = {0, 1};
  deep.z = deep.z_back = {1.0f};
  deep.alpha = {0.5f};
  const std::string path = temp_path("exr");
  hs::io::write_deep_exr(path, deep);
  expect_error([&] { hs::io::read_exr(path); }, Status::Unsupported);
}

// Little-endian EXR fields, for files our writer never produces (float attributes, a data window
// away from the origin, a deep file without ZBack). Uncompressed, so no zlib is needed.
class ExrBytes {
 public:
  void u8(uint8_t v) { bytes.push_back(char(v)); }
  void i32(int32_t v) { put(uint64_t(uint32_t(v)), 4); }
  void u64(uint64_t v) { put(v, 8); }
  void f32(float v) { put(bits(v), 4); }
  void text(const std::string& v) {  // null-terminated
    bytes.insert(bytes.end(), v.begin(), v.end());
    u8(0);
  }
  // An attribute whose value `write` emits; its size field is patched afterwards.
  void attribute(const std::string& name, const std::string& type, const std::function<void()>& write) {
    text(name);
    text(type);
    const size_t size_at = bytes.size();
    i32(0);
    write();
    const size_t size = bytes.size() - size_at - 4;
    for (int i = 0; i < 4; ++i) bytes[size_at + size_t(i)] = char(uint8_t(size >> (8 * i)));
  }
  // The header fields every single-part EXR needs, with FLOAT channels and no compression.
  void standard_header(const std::vector<std::string>& channels, int x0, int y0, int x1, int y1) {
    attribute("channels", "chlist", [&] {
      for (const std::string& name : channels) {  // must be sorted by name
        text(name);
        i32(2);                             // FLOAT
        for (int i = 0; i < 4; ++i) u8(0);  // pLinear, reserved
        i32(1);
        i32(1);  // x and y sampling
      }
      u8(0);
    });
    attribute("compression", "compression", [&] { u8(0); });  // NO_COMPRESSION: one line per chunk
    for (const char* window : {"dataWindow", "displayWindow"}) {
      attribute(window, "box2i", [&] {
        for (int v : {x0, y0, x1, y1}) i32(v);
      });
    }
    attribute("lineOrder", "lineOrder", [&] { u8(0); });
    attribute("pixelAspectRatio", "float", [&] { f32(1.0f); });
    attribute("screenWindowCenter", "v2f", [&] {
      f32(0.0f);
      f32(0.0f);
    });
    attribute("screenWindowWidth", "float", [&] { f32(1.0f); });
  }
  std::vector<char> bytes;

 private:
  void put(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) bytes.push_back(char(uint8_t(v >> (8 * i))));
  }
};

TEST(ExrIo, FloatAttributeAndOffsetDataWindowAreRead) {
  // 2 x 2 pixels with the data window at (10, 20): pixel (x, y) is stored at file (10 + x, 20 + y).
  ExrBytes exr;
  exr.bytes = {0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0};  // magic, version 2, single-part scanline
  exr.standard_header({"Y"}, 10, 20, 11, 21);
  exr.attribute("hs:float", "float", [&] { exr.f32(0.1f); });
  exr.u8(0);                                         // end of header
  const uint64_t table_end = exr.bytes.size() + 16;  // two line offsets
  const uint64_t chunk = 4 + 4 + 8;                  // y, size, 2 floats
  exr.u64(table_end);
  exr.u64(table_end + chunk);
  for (int y = 0; y < 2; ++y) {
    exr.i32(20 + y);
    exr.i32(8);
    exr.f32(float(2 * y + 1));
    exr.f32(float(2 * y + 2));
  }
  const std::string path = temp_path("exr");
  write_bytes(path, exr.bytes.data(), exr.bytes.size());

  const FlatImage image = hs::io::read_exr(path);
  EXPECT_EQ(image.width, 2);
  EXPECT_EQ(image.height, 2);
  ASSERT_EQ(image.channels.size(), 1u);
  EXPECT_EQ(image.channels[0].pixels, (std::vector<float>{1, 2, 3, 4}));
  const auto attributes = attribute_map(image.attributes);
  ASSERT_EQ(attributes.size(), 1u);  // the required fields are not reported
  ASSERT_TRUE(std::holds_alternative<double>(attributes.at("hs:float")));
  EXPECT_EQ(std::get<double>(attributes.at("hs:float")), double(0.1f));  // widened exactly
}

// ---------------------------------------------------------------------------------------------
// Deep EXR

// width x height pixels with the given per-pixel sample counts, sorted Z, volumetric ZBack.
DeepImage make_deep(int width, int height, const std::vector<uint32_t>& counts) {
  DeepImage image;
  image.width = width;
  image.height = height;
  image.sample_offsets = {0};
  for (size_t pixel = 0; pixel < counts.size(); ++pixel) {
    for (uint32_t s = 0; s < counts[pixel]; ++s) {
      const float z = 1.0f + 0.25f * float(pixel) + 0.0371f * float(s);
      image.z.push_back(z);
      image.z_back.push_back(s % 3 == 0 ? z : z + 0.01f * float(s));  // point and volume samples
      image.alpha.push_back(s % 4 == 0 ? 1.0f : 1.0f / float(s + 2));
    }
    image.sample_offsets.push_back(image.sample_offsets.back() + counts[pixel]);
  }
  return image;
}

void expect_same_deep(const DeepImage& written, const DeepImage& read) {
  ASSERT_EQ(read.width, written.width);
  ASSERT_EQ(read.height, written.height);
  EXPECT_EQ(read.sample_offsets, written.sample_offsets);
  ASSERT_EQ(read.z.size(), written.z.size());
  ASSERT_EQ(read.z_back.size(), written.z_back.size());
  ASSERT_EQ(read.alpha.size(), written.alpha.size());
  for (size_t s = 0; s < written.z.size(); ++s) {
    // FLOAT channels: exact.
    ASSERT_EQ(bits(read.z[s]), bits(written.z[s])) << s;
    ASSERT_EQ(bits(read.z_back[s]), bits(written.z_back[s])) << s;
    ASSERT_EQ(bits(read.alpha[s]), bits(written.alpha[s])) << s;
  }
}

TEST(DeepExrIo, ZeroOneAndManySamplesRoundTrip) {
  const DeepImage image = make_deep(4, 3, {0, 1, 5, 0, 2, 1, 0, 40, 3, 1, 0, 1});
  const std::string path = temp_path("exr");
  hs::io::write_deep_exr(path, image);
  expect_same_deep(image, hs::io::read_deep_exr(path));
}

TEST(DeepExrIo, EmptyAndNonSquareImagesRoundTrip) {
  const DeepImage empty = make_deep(3, 2, std::vector<uint32_t>(6, 0));
  std::string path = temp_path("empty.exr");
  hs::io::write_deep_exr(path, empty);
  expect_same_deep(empty, hs::io::read_deep_exr(path));

  std::vector<uint32_t> counts(7 * 19);
  for (size_t i = 0; i < counts.size(); ++i) counts[i] = uint32_t(i % 5);
  const DeepImage tall = make_deep(7, 19, counts);  // spans two ZIP blocks of 16 rows
  path = temp_path("tall.exr");
  hs::io::write_deep_exr(path, tall);
  expect_same_deep(tall, hs::io::read_deep_exr(path));
}

TEST(DeepExrIo, AttributesRoundTrip) {
  DeepImage image = make_deep(2, 1, {1, 2});
  image.attributes = {{"hs:method", std::string("opacity_shadow_maps")}, {"hs:layers", 32}, {"hs:far", 12.5}};
  const std::string path = temp_path("exr");
  hs::io::write_deep_exr(path, image);
  // The deep-only header fields (type, version, chunkCount) are reserved and not reported.
  EXPECT_EQ(attribute_map(hs::io::read_deep_exr(path).attributes), attribute_map(image.attributes));
}

TEST(DeepExrIo, BadOffsetsAreInvalidArgument) {
  const std::string path = temp_path("exr");
  const auto rejected = [&](const DeepImage& image) {
    expect_error([&] { hs::io::write_deep_exr(path, image); }, Status::InvalidArgument);
    EXPECT_FALSE(fs::exists(path));
  };
  const DeepImage good = make_deep(2, 2, {1, 0, 2, 3});
  DeepImage image = good;
  image.sample_offsets.pop_back();
  rejected(image);  // size != width * height + 1
  image = good;
  image.sample_offsets.push_back(6);
  rejected(image);
  image = good;
  image.sample_offsets = {1, 2, 2, 4, 6};
  rejected(image);  // does not start at 0
  image = good;
  image.sample_offsets = {0, 3, 1, 3, 6};
  rejected(image);  // decreases
  image = good;
  image.z.pop_back();
  rejected(image);  // end does not match the arrays
  image = good;
  image.alpha.push_back(1.0f);
  rejected(image);
  image = good;
  image.width = 0;
  rejected(image);
}

TEST(DeepExrIo, NonFiniteOrInconsistentSamplesAreInvalidArgument) {
  const std::string path = temp_path("exr");
  const DeepImage good = make_deep(2, 2, {1, 0, 2, 3});
  const auto rejected = [&](const std::function<void(DeepImage&)>& spoil) {
    DeepImage image = good;
    spoil(image);
    expect_error([&] { hs::io::write_deep_exr(path, image); }, Status::InvalidArgument);
  };
  rejected([](DeepImage& d) { d.z[2] = kNan; });
  rejected([](DeepImage& d) { d.z[0] = kInf; });
  rejected([](DeepImage& d) { d.z_back[1] = kNan; });
  rejected([](DeepImage& d) { d.z_back[1] = d.z[1] - 0.5f; });  // ZBack in front of Z
  rejected([](DeepImage& d) { d.alpha[3] = kNan; });
  rejected([](DeepImage& d) { d.alpha[3] = 1.5f; });
  rejected([](DeepImage& d) {
    std::swap(d.z[3], d.z[4]);
    d.z_back[3] = d.z[3];
    d.z_back[4] = d.z[4];
  });  // unsorted

  DeepImage far = good;
  far.z_back[0] = kInf;  // a sample reaching to infinity is valid
  hs::io::write_deep_exr(path, far);
  expect_same_deep(far, hs::io::read_deep_exr(path));
}

// A header size field that disagrees with its value (a fixed-size type, a channel list) sent
// OpenEXR down another path through the header than the one the size check walked: a 667-byte
// file made it allocate and clear 1.6 GB (fuzz/regressions/exr/timeout-size-field-mismatch).
// Both readers refuse such a header before OpenEXR reads it.
TEST(ExrIo, SizeFieldsThatDisagreeWithTheirValueAreIo) {
  const std::string flat = temp_path("flat.exr"), deep = temp_path("deep.exr");
  hs::io::write_exr(flat, make_image(3, 2, {"R"}));
  hs::io::write_deep_exr(deep, make_deep(2, 1, {1, 2}));
  // A copy of `path` with the size field after `name\0type\0` changed by `delta`.
  const auto patched = [&](const std::string& path, const std::string& name_and_type, int32_t delta) {
    std::vector<char> bytes = read_bytes(path);
    const auto found = std::search(bytes.begin(), bytes.end(), name_and_type.begin(), name_and_type.end());
    EXPECT_NE(found, bytes.end()) << name_and_type;
    const size_t at = size_t(found - bytes.begin()) + name_and_type.size();
    uint32_t size = 0;
    for (int i = 0; i < 4; ++i) size |= uint32_t(uint8_t(bytes[at + size_t(i)])) << (8 * i);
    size = uint32_t(int32_t(size) + delta);
    for (int i = 0; i < 4; ++i) bytes[at + size_t(i)] = char(size >> (8 * i));
    const std::string out = path + ".patched";
    write_bytes(out, bytes.data(), bytes.size());
    return out;
  };
  const std::string compression("compression\0compression\0", 24), chlist("channels\0chlist\0", 16);
  const auto read_flat = [](const std::string& p) { hs::io::read_exr(p); };
  const auto read_deep = [](const std::string& p) { hs::io::read_deep_exr(p); };
  for (const auto& [path, read] : {std::pair<std::string, std::function<void(const std::string&)>>{flat, read_flat},
                                   {deep, read_deep}}) {
    std::string message = expect_error([&] { read(patched(path, compression, 1)); }, Status::Io);
    EXPECT_NE(message.find("attribute 'compression' of type compression claims 2 bytes; the type has 1"),
              std::string::npos) << message;
    message = expect_error([&] { read(patched(path, chlist, 18)); }, Status::Io);
    EXPECT_NE(message.find("attribute 'channels' of type chlist claims"), std::string::npos) << message;
    EXPECT_NE(message.find("its channels take"), std::string::npos) << message;
    message = expect_error([&] { read(patched(path, chlist, -1)); }, Status::Io);
    EXPECT_NE(message.find("attribute 'channels' of type chlist"), std::string::npos) << message;
    read(patched(path, compression, 0));  // unchanged sizes still read
  }
}

// OpenEXR allocates tables per row of the data window before it decodes anything: a 530-byte file
// claiming a 51-million-row window took 6 s and 480 MB in its constructor (fuzz/regressions/exr/
// timeout-row-tables). The window is checked against the decode budget before OpenEXR opens it.
TEST(ExrIo, DataWindowBeyondTheBudgetIsRefusedBeforeOpenExrOpensIt) {
  const std::string flat = temp_path("flat.exr"), deep = temp_path("deep.exr");
  hs::io::write_exr(flat, make_image(3, 2, {"R"}));
  hs::io::write_deep_exr(deep, make_deep(2, 1, {1, 2}));
  for (const std::string& path : {flat, deep}) {
    std::vector<char> bytes = read_bytes(path);
    const std::string window("dataWindow\0box2i\0", 17);
    const auto found = std::search(bytes.begin(), bytes.end(), window.begin(), window.end());
    ASSERT_NE(found, bytes.end());
    const size_t ymax = size_t(found - bytes.begin()) + window.size() + 4 + 12;  // after the size field
    const uint32_t rows = 50000000;  // 50 M rows x 2 or 3 columns x 4 bytes: above a 64 MB budget
    for (int i = 0; i < 4; ++i) bytes[ymax + size_t(i)] = char(rows >> (8 * i));
    const std::string patched = path + ".tall";
    write_bytes(patched, bytes.data(), bytes.size());
    const size_t budget = size_t(64) << 20;
    const std::string message = expect_error(
        [&] { path == flat ? (void)hs::io::read_exr(patched, budget) : (void)hs::io::read_deep_exr(patched, budget); },
        Status::OutOfMemory);
    EXPECT_NE(message.find("pixels needs at least"), std::string::npos) << message;  // the header check's
    EXPECT_NE(message.find("above the reader's limit of 64 MB"), std::string::npos) << message;
  }
}

TEST(DeepExrIo, TruncatedOrCorruptFileIsIo) {
  const std::string path = temp_path("exr");
  std::vector<uint32_t> counts(5 * 20);
  for (size_t i = 0; i < counts.size(); ++i) counts[i] = uint32_t((i * 7) % 4);
  hs::io::write_deep_exr(path, make_deep(5, 20, counts));
  const auto read = [](const std::string& p) { hs::io::read_deep_exr(p); };
  expect_truncations_fail(path, read);
  const size_t size = read_bytes(path).size();
  expect_corruption_fails(path, 0, 4, 'x', read);
  expect_corruption_fails(path, size - 48, 48, char(0xA5), read);
  const std::string missing = temp_path("missing.exr");
  const std::string message = expect_error([&] { read(missing); }, Status::Io);
  EXPECT_NE(message.find(missing), std::string::npos) << message;
}

TEST(DeepExrIo, MissingZBackMeansPointSamples) {
  // 2 x 1 pixels, data window at (5, 7), channels A and Z only: 2 samples, then 1.
  ExrBytes exr;
  exr.bytes = {0x76, 0x2f, 0x31, 0x01, 2, 0x08, 0, 0};  // version 2 with the non-image (deep) flag
  exr.standard_header({"A", "Z"}, 5, 7, 6, 7);
  exr.attribute("type", "string", [&] {  // a string attribute's size is its length, no terminator
    const std::string type = "deepscanline";
    exr.bytes.insert(exr.bytes.end(), type.begin(), type.end());
  });
  exr.attribute("version", "int", [&] { exr.i32(1); });
  exr.attribute("chunkCount", "int", [&] { exr.i32(1); });
  exr.u8(0);
  exr.u64(exr.bytes.size() + 8);  // the one chunk follows its offset
  exr.i32(7);                     // y
  exr.u64(8);                     // sample count table: 2 cumulative int32 counts
  exr.u64(24);                    // sample data, packed = unpacked without compression
  exr.u64(24);
  exr.i32(2);
  exr.i32(3);
  for (float a : {0.25f, 0.5f, 1.0f}) exr.f32(a);  // A, then Z: each channel's samples together
  for (float z : {1.0f, 2.0f, 3.0f}) exr.f32(z);
  const std::string path = temp_path("exr");
  write_bytes(path, exr.bytes.data(), exr.bytes.size());

  const DeepImage image = hs::io::read_deep_exr(path);
  EXPECT_EQ(image.width, 2);
  EXPECT_EQ(image.height, 1);
  EXPECT_EQ(image.sample_offsets, (std::vector<uint32_t>{0, 2, 3}));
  EXPECT_EQ(image.alpha, (std::vector<float>{0.25f, 0.5f, 1.0f}));
  EXPECT_EQ(image.z, (std::vector<float>{1.0f, 2.0f, 3.0f}));
  EXPECT_EQ(image.z_back, image.z);
}

TEST(DeepExrIo, FlatFileIsNotReadAsDeep) {
  const std::string path = temp_path("exr");
  hs::io::write_exr(path, make_image(2, 2, {"Z", "A"}));
  expect_error([&] { hs::io::read_deep_exr(path); }, Status::Unsupported);
}

TEST(DeepExrIo, UnwritablePathIsIo) {
  const std::string path = temp_path("no_such_dir") + "/deep.exr";
  const std::string message =
      expect_error([&] { hs::io::write_deep_exr(path, make_deep(1, 1, {1})); }, Status::Io);
  EXPECT_NE(message.find(path), std::string::npos) << message;
}

// ---------------------------------------------------------------------------------------------
// PNG

// The value write_png_preview must store for a straight (un-premultiplied) linear value.
uint8_t expected_8bit(float linear) {
  return uint8_t(std::lround(std::clamp(hs::io::srgb_oetf(linear), 0.0f, 1.0f) * 255.0f));
}

std::vector<uint8_t> write_and_read(const std::string& path, int width, int height,
                                    const std::vector<float>& rgba, float exposure = 0.0f) {
  hs::io::write_png_preview(path, width, height, rgba.data(), exposure);
  int read_width = 0, read_height = 0;
  std::vector<uint8_t> pixels = hs::io::read_png_rgba8(path, &read_width, &read_height);
  EXPECT_EQ(read_width, width);
  EXPECT_EQ(read_height, height);
  EXPECT_EQ(pixels.size(), size_t(width) * size_t(height) * 4);
  return pixels;
}

TEST(PngIo, SrgbOetfKnownValues) {
  EXPECT_EQ(hs::io::srgb_oetf(0.0f), 0.0f);
  EXPECT_NEAR(hs::io::srgb_oetf(1.0f), 1.0f, 1e-6f);  // 1.055 - 0.055 in float arithmetic
  // The two pieces meet at 0.0031308 -> 0.04045 (the standard's rounded constants: ~1e-5 apart).
  EXPECT_NEAR(hs::io::srgb_oetf(0.0031308f), 0.04045f, 1e-4f);
  EXPECT_NEAR(hs::io::srgb_oetf(0.0031309f), 0.04045f, 1e-4f);
  // 1.055 * 0.5^(1/2.4) - 0.055 = 0.73536; 1e-3 covers the 4-digit reference value.
  EXPECT_NEAR(hs::io::srgb_oetf(0.5f), 0.7354f, 1e-3f);
  EXPECT_NEAR(hs::io::srgb_oetf(0.001f), 0.01292f, 1e-7f);  // linear segment
}

TEST(PngIo, GradientRoundTripsToExpectedBytes) {
  // Row 0: ramps 0..1 in R, 1..0 in G, squared in B; row 1: the same above 1 and below 0 (clamped).
  const int width = 256, height = 2;
  std::vector<float> rgba;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const float t = float(x) / float(width - 1);
      const float offset = y == 0 ? 0.0f : 1.0f;
      rgba.insert(rgba.end(), {t + offset, 1.0f - t - offset, t * t, 1.0f});
    }
  }
  const std::vector<uint8_t> pixels = write_and_read(temp_path("png"), width, height, rgba);
  // Exact: the expectation runs the same float OETF and rounding, and 8-bit PNG stores bytes as is.
  for (size_t i = 0; i < size_t(width * height); ++i) {
    for (size_t c = 0; c < 3; ++c)
      ASSERT_EQ(int(pixels[4 * i + c]), int(expected_8bit(rgba[4 * i + c]))) << i;
    ASSERT_EQ(pixels[4 * i + 3], 255);
  }
  EXPECT_EQ(pixels[0], 0);              // linear 0
  EXPECT_EQ(pixels[4 * 255], 255);      // linear 1
  EXPECT_EQ(pixels[4 * 128 + 0], 188);  // linear 128/255 = 0.502 -> sRGB 0.7364 -> 187.8
  EXPECT_EQ(pixels[4 * 256 + 0], 255);  // above 1 clamps
  EXPECT_EQ(pixels[4 * 256 + 1], 0);    // below 0 clamps
}

TEST(PngIo, PremultipliedAlphaIsDividedOutBeforeOetf) {
  const std::vector<float> rgba = {0.25f, 0.25f, 0.25f, 0.5f,  // half-covered grey 0.5
                                   0.1f,  0.05f, 0.0f,  0.2f,  // straight (0.5, 0.25, 0)
                                   0.3f,  0.3f,  0.3f,  0.0f,  // no coverage: no colour
                                   0.5f,  0.5f,  0.5f,  1.0f};
  const std::vector<uint8_t> p = write_and_read(temp_path("png"), 2, 2, rgba);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(int(p[c]), int(expected_8bit(0.5f))) << c;
  EXPECT_EQ(p[3], 128);  // 0.5 * 255 = 127.5 rounds away from zero
  EXPECT_EQ(int(p[4]), int(expected_8bit(0.5f)));
  EXPECT_EQ(int(p[5]), int(expected_8bit(0.25f)));
  EXPECT_EQ(int(p[6]), 0);
  EXPECT_EQ(int(p[7]), int(std::lround(0.2f * 255.0f)));
  EXPECT_EQ(p[8], 0);
  EXPECT_EQ(p[11], 0);
  // The half-covered pixel's colour equals the fully covered 0.5 pixel's.
  EXPECT_EQ(p[0], p[12]);
}

TEST(PngIo, ExposureScalesLinearValuesBeforeOetf) {
  const std::vector<float> rgba = {0.05f, 0.2f, 0.4f, 1.0f, 0.1f, 0.02f, 0.3f, 0.5f};
  const std::vector<uint8_t> plus = write_and_read(temp_path("plus.png"), 2, 1, rgba, 1.0f);
  const std::vector<uint8_t> minus = write_and_read(temp_path("minus.png"), 2, 1, rgba, -2.0f);
  for (size_t i = 0; i < 2; ++i) {
    const float alpha = rgba[4 * i + 3];
    for (size_t c = 0; c < 3; ++c) {
      // Scaling by 2^n is exact in float, so the expected bytes match exactly.
      EXPECT_EQ(int(plus[4 * i + c]), int(expected_8bit(2.0f * rgba[4 * i + c] / alpha))) << i << c;
      EXPECT_EQ(int(minus[4 * i + c]), int(expected_8bit(0.25f * rgba[4 * i + c] / alpha))) << i << c;
    }
    EXPECT_EQ(int(plus[4 * i + 3]), int(std::lround(alpha * 255.0f)));  // alpha is not exposed
  }
}

TEST(PngIo, NanPixelsPreviewAsZero) {
  const std::vector<float> rgba = {kNan, 0.5f, kInf, kNan,   // alpha NaN -> 0: no colour survives
                                   kNan, kInf, 0.5f, 1.0f};  // colour NaN -> 0, +Inf clamps to 1
  const std::vector<uint8_t> p = write_and_read(temp_path("png"), 2, 1, rgba);
  EXPECT_EQ(p[0], 0);
  EXPECT_EQ(p[1], 0);
  EXPECT_EQ(p[2], 0);
  EXPECT_EQ(p[3], 0);
  EXPECT_EQ(p[4], 0);
  EXPECT_EQ(p[5], 255);
  EXPECT_EQ(int(p[6]), int(expected_8bit(0.5f)));
  EXPECT_EQ(p[7], 255);
}

// A minimal 8-bit RGB PNG built byte by byte (stored, uncompressed deflate block), so the test
// needs neither png.h nor zlib.
std::vector<char> tiny_rgb_png(int width, int height, const std::vector<uint8_t>& rgb) {
  const auto crc32 = [](const std::vector<uint8_t>& data) {
    uint32_t crc = 0xFFFFFFFFu;
    for (uint8_t byte : data) {
      crc ^= byte;
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
  };
  const auto be32 = [](std::vector<uint8_t>& out, uint32_t v) {
    for (int shift = 24; shift >= 0; shift -= 8) out.push_back(uint8_t(v >> shift));
  };
  std::vector<uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  const auto chunk = [&](const char* type, const std::vector<uint8_t>& data) {
    be32(png, uint32_t(data.size()));
    std::vector<uint8_t> typed(type, type + 4);
    typed.insert(typed.end(), data.begin(), data.end());
    png.insert(png.end(), typed.begin(), typed.end());
    be32(png, crc32(typed));
  };
  std::vector<uint8_t> ihdr;
  be32(ihdr, uint32_t(width));
  be32(ihdr, uint32_t(height));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // 8-bit, colour type 2 (RGB)
  chunk("IHDR", ihdr);
  std::vector<uint8_t> raw;  // each row: filter byte 0, then RGB
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), rgb.begin() + 3 * y * width, rgb.begin() + 3 * (y + 1) * width);
  }
  uint32_t a = 1, b = 0;  // Adler-32
  for (uint8_t byte : raw) {
    a = (a + byte) % 65521;
    b = (b + a) % 65521;
  }
  std::vector<uint8_t> zlib = {0x78,
                               0x01,
                               0x01,
                               uint8_t(raw.size()),
                               uint8_t(raw.size() >> 8),
                               uint8_t(~raw.size()),
                               uint8_t(~raw.size() >> 8)};
  zlib.insert(zlib.end(), raw.begin(), raw.end());
  be32(zlib, (b << 16) | a);
  chunk("IDAT", zlib);
  chunk("IEND", {});
  return std::vector<char>(png.begin(), png.end());
}

TEST(PngIo, RgbPngReadsWithOpaqueAlpha) {
  const std::vector<uint8_t> rgb = {10, 20, 30, 40, 50, 60, 70, 80, 90, 200, 210, 220};
  const std::vector<char> bytes = tiny_rgb_png(2, 2, rgb);
  const std::string path = temp_path("png");
  write_bytes(path, bytes.data(), bytes.size());
  int width = 0, height = 0;
  const std::vector<uint8_t> rgba = hs::io::read_png_rgba8(path, &width, &height);
  EXPECT_EQ(width, 2);
  EXPECT_EQ(height, 2);
  ASSERT_EQ(rgba.size(), 16u);
  for (size_t i = 0; i < 4; ++i) {
    for (size_t c = 0; c < 3; ++c) EXPECT_EQ(rgba[4 * i + c], rgb[3 * i + c]) << i;
    EXPECT_EQ(rgba[4 * i + 3], 255);
  }
}

TEST(PngIo, ErrorsAreReported) {
  const std::vector<float> rgba(4 * 4, 0.5f);
  const std::string missing_dir = temp_path("no_such_dir") + "/preview.png";
  std::string message =
      expect_error([&] { hs::io::write_png_preview(missing_dir, 2, 2, rgba.data()); }, Status::Io);
  EXPECT_NE(message.find(missing_dir), std::string::npos) << message;

  const std::string path = temp_path("png");
  expect_error([&] { hs::io::write_png_preview(path, 2, 2, nullptr); }, Status::InvalidArgument);
  expect_error([&] { hs::io::write_png_preview(path, 0, 2, rgba.data()); }, Status::InvalidArgument);
  expect_error([&] { hs::io::write_png_preview(path, 2, 70000, rgba.data()); }, Status::InvalidArgument);
  expect_error([&] { hs::io::write_png_preview(path, 2, 2, rgba.data(), kNan); }, Status::InvalidArgument);
  EXPECT_FALSE(fs::exists(path));

  int width = 0, height = 0;
  const std::string missing = temp_path("missing.png");
  message = expect_error([&] { hs::io::read_png_rgba8(missing, &width, &height); }, Status::Io);
  EXPECT_NE(message.find(missing), std::string::npos) << message;
  expect_error([&] { hs::io::read_png_rgba8(missing, nullptr, &height); }, Status::InvalidArgument);

  // Truncated: a valid preview cut before its pixel data ends.
  hs::io::write_png_preview(path, 2, 2, rgba.data());
  const std::vector<char> bytes = read_bytes(path);
  const std::string cut = temp_path("cut.png");
  for (size_t length : {size_t(0), size_t(7), size_t(30), bytes.size() - 20}) {
    write_bytes(cut, bytes.data(), length);
    expect_error([&] { hs::io::read_png_rgba8(cut, &width, &height); }, Status::Io);
  }
}

}  // namespace
