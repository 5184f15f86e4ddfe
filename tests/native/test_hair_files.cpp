// Tests for the .tfx and .hair loaders on files built byte by byte in memory, plus the real
// Sintel groom when the shared data folder is present.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <glm/common.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>

#include "core/error.h"
#include "core/strands.h"
#include "io/hair_files.h"

namespace {

using hs::Status;
using hs::Strands;
using hs::io::HairLoadOptions;
using hs::io::UpAxis;

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();

// Appends little-endian fields, whatever the host's byte order, and patches them in place.
class ByteWriter {
 public:
  void u16(uint16_t value) { put(value, 2); }
  void u32(uint32_t value) { put(value, 4); }
  void f32(float value) {
    uint32_t bits;
    std::memcpy(&bits, &value, sizeof bits);
    u32(bits);
  }
  void vec3(const glm::vec3& v) {
    f32(v.x);
    f32(v.y);
    f32(v.z);
  }
  void vec4(const glm::vec4& v) {
    vec3(glm::vec3(v));
    f32(v.w);
  }
  void text(const char* chars, size_t count) { bytes.insert(bytes.end(), chars, chars + count); }
  void zeros(size_t count) { bytes.insert(bytes.end(), count, 0); }
  void patch_u32(size_t offset, uint32_t value) {
    for (int i = 0; i < 4; ++i) bytes[offset + size_t(i)] = uint8_t(value >> (8 * i));
  }
  void patch_f32(size_t offset, float value) {
    uint32_t bits;
    std::memcpy(&bits, &value, sizeof bits);
    patch_u32(offset, bits);
  }
  size_t size() const { return bytes.size(); }

  std::vector<uint8_t> bytes;

 private:
  void put(uint32_t value, int count) {
    for (int i = 0; i < count; ++i) bytes.push_back(uint8_t(value >> (8 * i)));
  }
};

// ---------------------------------------------------------------------------------------------
// TressFX writer

// Header field offsets, for patching.
constexpr size_t kTfxVersion = 0;
constexpr size_t kTfxStrandCount = 4;
constexpr size_t kTfxVerticesPerStrand = 8;
constexpr size_t kTfxPositionsAt = 12;
constexpr size_t kTfxThicknessAt = 24;
constexpr size_t kTfxColorsAt = 28;

struct TfxContent {
  uint32_t vertices_per_strand = 0;
  std::vector<glm::vec4> positions;  // strand after strand
  std::vector<float> thickness;      // per strand; empty = absent
  std::vector<glm::vec4> colors;     // per vertex; empty = absent
  float version = 4.0f;
};

// Header, then positions, thickness and colours back to back, so the last array ends at EOF and
// every shorter prefix is a truncated file.
std::vector<uint8_t> make_tfx(const TfxContent& content) {
  const uint32_t strand_count = uint32_t(content.positions.size() / content.vertices_per_strand);
  const uint32_t positions_at = 160;
  const uint32_t thickness_at = positions_at + uint32_t(16 * content.positions.size());
  const uint32_t colors_at = thickness_at + uint32_t(4 * content.thickness.size());
  ByteWriter out;
  out.f32(content.version);
  out.u32(strand_count);
  out.u32(content.vertices_per_strand);
  out.u32(positions_at);
  out.u32(0);  // strand UVs
  out.u32(0);  // vertex UVs
  out.u32(content.thickness.empty() ? 0 : thickness_at);
  out.u32(content.colors.empty() ? 0 : colors_at);
  out.zeros(32 * 4);  // reserved
  for (const glm::vec4& p : content.positions) out.vec4(p);
  for (float t : content.thickness) out.f32(t);
  for (const glm::vec4& c : content.colors) out.vec4(c);
  return out.bytes;
}

// Two strands of three points, Y-up, root w = 0 and the rest movable.
TfxContent two_strand_tfx() {
  TfxContent content;
  content.vertices_per_strand = 3;
  content.positions = {{1.0f, 2.0f, 3.0f, 0.0f},   {1.0f, 2.5f, 3.25f, 1.0f},   {1.0f, 3.0f, 3.5f, 1.0f},
                       {-1.0f, 0.5f, -2.0f, 0.0f}, {-1.5f, 0.75f, -2.0f, 1.0f}, {-2.0f, 1.0f, -2.0f, 1.0f}};
  return content;
}

// ---------------------------------------------------------------------------------------------
// cyHair writer

constexpr uint32_t kSegmentsBit = 1u << 0;
constexpr uint32_t kPointsBit = 1u << 1;
constexpr uint32_t kThicknessBit = 1u << 2;
constexpr uint32_t kTransparencyBit = 1u << 3;
constexpr uint32_t kColorBit = 1u << 4;

constexpr size_t kHairStrandCount = 4;
constexpr size_t kHairPointCount = 8;
constexpr size_t kHairFlags = 12;

struct CyHairContent {
  uint32_t strand_count = 0;
  std::vector<uint16_t> segments;  // per strand; empty = absent (defaultSegments applies)
  std::vector<glm::vec3> points;
  std::vector<float> thickness;     // per point; empty = absent
  std::vector<float> transparency;  // per point; empty = absent
  std::vector<glm::vec3> colors;    // per point; empty = absent
  uint32_t default_segments = 0;
  float default_thickness = 0.02f;
  float default_transparency = 0.25f;
  glm::vec3 default_color{0.5f, 0.25f, 0.125f};
};

std::vector<uint8_t> make_cyhair(const CyHairContent& content) {
  uint32_t flags = kPointsBit;
  if (!content.segments.empty()) flags |= kSegmentsBit;
  if (!content.thickness.empty()) flags |= kThicknessBit;
  if (!content.transparency.empty()) flags |= kTransparencyBit;
  if (!content.colors.empty()) flags |= kColorBit;
  ByteWriter out;
  out.text("HAIR", 4);
  out.u32(content.strand_count);
  out.u32(uint32_t(content.points.size()));
  out.u32(flags);
  out.u32(content.default_segments);
  out.f32(content.default_thickness);
  out.f32(content.default_transparency);
  out.vec3(content.default_color);
  out.zeros(88);  // info
  for (uint16_t s : content.segments) out.u16(s);
  for (const glm::vec3& p : content.points) out.vec3(p);
  for (float t : content.thickness) out.f32(t);
  for (float t : content.transparency) out.f32(t);
  for (const glm::vec3& c : content.colors) out.vec3(c);
  return out.bytes;
}

// Three strands of 2, 0 and 1 segments (3, 1 and 2 points), Y-up.
CyHairContent three_strand_cyhair() {
  CyHairContent content;
  content.strand_count = 3;
  content.segments = {2, 0, 1};
  content.points = {{0.0f, 1.0f, 2.0f}, {0.5f, 1.5f, 2.5f},    {1.0f, 2.0f, 3.0f},
                    {4.0f, 5.0f, 6.0f}, {-1.0f, -2.0f, -3.0f}, {-1.25f, -2.5f, -3.75f}};
  return content;
}

// ---------------------------------------------------------------------------------------------
// Helpers

Strands parse_tfx(const std::vector<uint8_t>& bytes, const HairLoadOptions& options = {}) {
  return hs::io::parse_tfx(bytes.data(), bytes.size(), "test.tfx", options);
}

Strands parse_cyhair(const std::vector<uint8_t>& bytes, const HairLoadOptions& options = {}) {
  return hs::io::parse_cyhair(bytes.data(), bytes.size(), "test.hair", options);
}

// Runs `call`, expects an hs::Error with `expected` status and returns its message.
template <class Call>
std::string error_message(Status expected, const Call& call) {
  try {
    call();
  } catch (const hs::Error& error) {
    EXPECT_EQ(int(error.status()), int(expected)) << error.what();
    return error.what();
  }
  ADD_FAILURE() << "expected an hs::Error, but the call succeeded";
  return {};
}

void expect_vec3_eq(const glm::vec3& actual, const glm::vec3& expected) {
  EXPECT_EQ(actual.x, expected.x);
  EXPECT_EQ(actual.y, expected.y);
  EXPECT_EQ(actual.z, expected.z);
}

// Every prefix shorter than the whole file must be refused as Io. Each prefix is copied into a
// buffer of exactly its length, so a read past it lands in AddressSanitizer's redzone.
template <class Parse>
void expect_every_prefix_rejected(const std::vector<uint8_t>& bytes, const Parse& parse) {
  for (size_t length = 0; length < bytes.size(); ++length) {
    SCOPED_TRACE("prefix of " + std::to_string(length) + " bytes");
    const std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + std::ptrdiff_t(length));
    error_message(Status::Io, [&] { parse(prefix.data(), prefix.size()); });
    if (::testing::Test::HasFailure()) return;  // one report is enough
  }
}

// A fresh file path per test, so tests can run in parallel processes.
std::filesystem::path temp_path(const std::string& extension) {
  const std::filesystem::path dir = HS_TEST_TMP_DIR;
  std::filesystem::create_directories(dir);
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return dir / (std::string(info->test_suite_name()) + "_" + info->name() + extension);
}

std::string write_file(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  out.close();
  EXPECT_TRUE(out) << "could not write " << path;
  return path.string();
}

// ---------------------------------------------------------------------------------------------
// TressFX

TEST(TfxLoader, ParsesPositionsAndTurnsYUpIntoZUp) {
  const Strands strands = parse_tfx(make_tfx(two_strand_tfx()));
  ASSERT_EQ(strands.strand_count(), 2u);
  ASSERT_EQ(strands.point_count(), 6u);
  EXPECT_EQ(strands.segment_count(), 4u);
  EXPECT_EQ(strands.offsets, (std::vector<uint32_t>{0, 3, 6}));
  // Exact: Y-up -> Z-up only swaps and negates coordinates. (x, y, z) -> (x, -z, y).
  expect_vec3_eq(strands.points[0], {1.0f, -3.0f, 2.0f});
  expect_vec3_eq(strands.points[1], {1.0f, -3.25f, 2.5f});
  expect_vec3_eq(strands.points[2], {1.0f, -3.5f, 3.0f});
  expect_vec3_eq(strands.points[3], {-1.0f, 2.0f, 0.5f});
  expect_vec3_eq(strands.points[4], {-1.5f, 2.0f, 0.75f});
  expect_vec3_eq(strands.points[5], {-2.0f, 2.0f, 1.0f});
  const HairLoadOptions defaults;
  EXPECT_EQ(strands.radius, std::vector<float>(6, defaults.default_radius));
  EXPECT_EQ(strands.opacity, std::vector<float>(6, 1.0f));
  EXPECT_TRUE(strands.color.empty());
}

TEST(TfxLoader, KeepsCoordinatesWhenZIsUp) {
  HairLoadOptions options;
  options.up = UpAxis::Z;
  const TfxContent content = two_strand_tfx();
  const Strands strands = parse_tfx(make_tfx(content), options);
  ASSERT_EQ(strands.point_count(), 6u);
  for (size_t i = 0; i < 6; ++i) expect_vec3_eq(strands.points[i], glm::vec3(content.positions[i]));
}

TEST(TfxLoader, ScalesDefaultRadiusByStrandThickness) {
  TfxContent content = two_strand_tfx();
  content.thickness = {2.0f, 0.5f};
  HairLoadOptions options;
  options.default_radius = 1e-4f;
  options.default_opacity = 0.75f;
  const Strands strands = parse_tfx(make_tfx(content), options);
  ASSERT_EQ(strands.radius.size(), 6u);
  // Multiplying by 2 and 0.5 is exact in binary floating point.
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(strands.radius[i], 2e-4f);
  for (size_t i = 3; i < 6; ++i) EXPECT_EQ(strands.radius[i], 5e-5f);
  EXPECT_EQ(strands.opacity, std::vector<float>(6, 0.75f));  // TressFX has no transparency
}

TEST(TfxLoader, ReadsVertexColours) {
  TfxContent content = two_strand_tfx();
  for (int i = 0; i < 6; ++i)
    content.colors.push_back({0.125f * float(i), 0.5f, 1.0f - 0.125f * float(i), 0.3f});
  const Strands strands = parse_tfx(make_tfx(content));
  ASSERT_EQ(strands.color.size(), 6u);
  for (size_t i = 0; i < 6; ++i)
    expect_vec3_eq(strands.color[i], glm::vec3(content.colors[i]));  // alpha dropped
}

TEST(TfxLoader, KeepsSinglePointStrands) {
  TfxContent content;
  content.vertices_per_strand = 1;
  content.positions = {{0.0f, 0.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 1.0f, 0.0f}};
  const Strands strands = parse_tfx(make_tfx(content));
  EXPECT_EQ(strands.offsets, (std::vector<uint32_t>{0, 1, 2}));
  EXPECT_EQ(strands.segment_count(), 0u);
}

TEST(TfxLoader, AcceptsZeroStrands) {
  TfxContent content;
  content.vertices_per_strand = 16;
  const Strands strands = parse_tfx(make_tfx(content));
  EXPECT_EQ(strands.strand_count(), 0u);
  EXPECT_EQ(strands.point_count(), 0u);
}

TEST(TfxLoader, AcceptsEveryVersion4) {
  for (float version : {4.0f, 4.5f, 4.99f}) {
    TfxContent content = two_strand_tfx();
    content.version = version;
    EXPECT_EQ(parse_tfx(make_tfx(content)).point_count(), 6u) << "version " << version;
  }
}

TEST(TfxLoader, RejectsEveryTruncatedPrefix) {
  TfxContent content = two_strand_tfx();
  content.thickness = {1.0f, 2.0f};
  content.colors.assign(6, glm::vec4(0.5f));
  expect_every_prefix_rejected(
      make_tfx(content), [](const uint8_t* data, size_t size) { hs::io::parse_tfx(data, size, "cut.tfx"); });
}

TEST(TfxLoader, RejectsHugeStrandCountBeforeAllocating) {
  std::vector<uint8_t> bytes = make_tfx(two_strand_tfx());
  ByteWriter writer{bytes};
  writer.patch_u32(kTfxStrandCount, 1u << 31);
  // Without a point limit, only the file-size check stands between this header and a 100+ GiB
  // allocation (which would surface as OutOfMemory, not Io).
  HairLoadOptions options;
  options.max_points = std::numeric_limits<uint64_t>::max();
  const std::string message = error_message(Status::Io, [&] { parse_tfx(writer.bytes, options); });
  EXPECT_NE(message.find("offsetVertexPosition"), std::string::npos) << message;
  EXPECT_NE(message.find(std::to_string(writer.size()) + " bytes"), std::string::npos) << message;
}

TEST(TfxLoader, RejectsHugeVertexCountThatOverflows32Bits) {
  std::vector<uint8_t> bytes = make_tfx(two_strand_tfx());
  ByteWriter writer{bytes};
  writer.patch_u32(kTfxStrandCount, 0xFFFFFFFFu);
  writer.patch_u32(kTfxVerticesPerStrand, 0xFFFFFFFFu);  // product wraps to 1 in 32 bits
  HairLoadOptions options;
  options.max_points = std::numeric_limits<uint64_t>::max();
  error_message(Status::Io, [&] { parse_tfx(writer.bytes, options); });
  writer.patch_u32(kTfxStrandCount, 1);
  error_message(Status::Io, [&] { parse_tfx(writer.bytes, options); });
}

TEST(TfxLoader, RejectsZeroVerticesPerStrand) {
  std::vector<uint8_t> bytes = make_tfx(two_strand_tfx());
  ByteWriter writer{bytes};
  writer.patch_u32(kTfxVerticesPerStrand, 0);
  const std::string message = error_message(Status::Io, [&] { parse_tfx(writer.bytes); });
  EXPECT_NE(message.find("numVerticesPerStrand"), std::string::npos) << message;
}

TEST(TfxLoader, RejectsOffsetsPastEndOfFile) {
  TfxContent content = two_strand_tfx();
  content.thickness = {1.0f, 1.0f};
  content.colors.assign(6, glm::vec4(1.0f));
  const std::vector<uint8_t> good = make_tfx(content);
  for (const auto& [field_at, field_name] :
       {std::pair<size_t, std::string>{kTfxPositionsAt, "offsetVertexPosition"},
        {kTfxThicknessAt, "offsetStrandThickness"},
        {kTfxColorsAt, "offsetVertexColor"}}) {
    ByteWriter writer{good};
    writer.patch_u32(field_at, 100000);
    const std::string message = error_message(Status::Io, [&] { parse_tfx(writer.bytes); });
    EXPECT_NE(message.find(field_name), std::string::npos) << message;
    EXPECT_NE(message.find("100000"), std::string::npos) << message;
    // An array that starts inside the file but runs past its end is just as corrupt.
    writer.patch_u32(field_at, uint32_t(good.size() - 4));
    error_message(Status::Io, [&] { parse_tfx(writer.bytes); });
  }
}

TEST(TfxLoader, RejectsOffsetInsideHeaderAndMissingPositions) {
  ByteWriter writer{make_tfx(two_strand_tfx())};
  writer.patch_u32(kTfxPositionsAt, 8);
  EXPECT_NE(error_message(Status::Io, [&] { parse_tfx(writer.bytes); }).find("header"), std::string::npos);
  writer.patch_u32(kTfxPositionsAt, 0);
  EXPECT_NE(error_message(Status::Io, [&] { parse_tfx(writer.bytes); }).find("offsetVertexPosition"),
            std::string::npos);
}

TEST(TfxLoader, RejectsUnsupportedVersion) {
  for (float version : {3.0f, 5.0f, 0.0f, kNan}) {
    ByteWriter writer{make_tfx(two_strand_tfx())};
    writer.patch_f32(kTfxVersion, version);
    const std::string message = error_message(Status::Io, [&] { parse_tfx(writer.bytes); });
    EXPECT_NE(message.find("unsupported TressFX version"), std::string::npos) << message;
  }
}

TEST(TfxLoader, RejectsNanCoordinate) {
  TfxContent content = two_strand_tfx();
  content.positions[4].y = kNan;
  error_message(Status::InvalidArgument, [&] { parse_tfx(make_tfx(content)); });
}

TEST(TfxLoader, RejectsNanThicknessAndColour) {
  TfxContent content = two_strand_tfx();
  content.thickness = {1.0f, kNan};
  error_message(Status::InvalidArgument, [&] { parse_tfx(make_tfx(content)); });
  content.thickness.clear();
  content.colors.assign(6, glm::vec4(1.0f));
  content.colors[2].z = kNan;
  error_message(Status::InvalidArgument, [&] { parse_tfx(make_tfx(content)); });
}

TEST(TfxLoader, RefusesMoreThanMaxPoints) {
  const std::vector<uint8_t> bytes = make_tfx(two_strand_tfx());
  HairLoadOptions options;
  options.max_points = 5;
  const std::string message = error_message(Status::OutOfMemory, [&] { parse_tfx(bytes, options); });
  EXPECT_NE(message.find("max_points"), std::string::npos) << message;
  options.max_points = 6;
  EXPECT_EQ(parse_tfx(bytes, options).point_count(), 6u);
}

// ---------------------------------------------------------------------------------------------
// cyHair

TEST(CyHairLoader, ParsesSegmentsArrayAndHeaderDefaults) {
  const CyHairContent content = three_strand_cyhair();
  const Strands strands = parse_cyhair(make_cyhair(content));
  EXPECT_EQ(strands.offsets, (std::vector<uint32_t>{0, 3, 4, 6}));
  EXPECT_EQ(strands.segment_count(), 3u);  // 2 + 0 + 1
  ASSERT_EQ(strands.point_count(), 6u);
  // Exact: Y-up -> Z-up only swaps and negates coordinates.
  for (size_t i = 0; i < 6; ++i) {
    const glm::vec3& p = content.points[i];
    expect_vec3_eq(strands.points[i], {p.x, -p.z, p.y});
  }
  // Halving and 1 - 0.25 are exact in binary floating point.
  EXPECT_EQ(strands.radius, std::vector<float>(6, 0.01f));
  EXPECT_EQ(strands.opacity, std::vector<float>(6, 0.75f));
  ASSERT_EQ(strands.color.size(), 6u);
  for (const glm::vec3& c : strands.color) expect_vec3_eq(c, content.default_color);
}

TEST(CyHairLoader, ReadsPerPointThicknessTransparencyAndColour) {
  CyHairContent content = three_strand_cyhair();
  content.thickness = {0.5f, 0.25f, 0.125f, 1.0f, 2.0f, 0.0f};
  content.transparency = {0.0f, 0.5f, 1.0f, 0.25f, -0.5f, 1.5f};
  for (int i = 0; i < 6; ++i) content.colors.push_back({0.1f * float(i), 0.2f, 0.3f});
  const Strands strands = parse_cyhair(make_cyhair(content));
  // Halving and 1 - t for these t are exact; -0.5 and 1.5 are clamped into [0, 1].
  EXPECT_EQ(strands.radius, (std::vector<float>{0.25f, 0.125f, 0.0625f, 0.5f, 1.0f, 0.0f}));
  EXPECT_EQ(strands.opacity, (std::vector<float>{1.0f, 0.5f, 0.0f, 0.75f, 1.0f, 0.0f}));
  ASSERT_EQ(strands.color.size(), 6u);
  for (size_t i = 0; i < 6; ++i) expect_vec3_eq(strands.color[i], content.colors[i]);
}

TEST(CyHairLoader, KeepsCoordinatesWhenZIsUp) {
  HairLoadOptions options;
  options.up = UpAxis::Z;
  const CyHairContent content = three_strand_cyhair();
  const Strands strands = parse_cyhair(make_cyhair(content), options);
  ASSERT_EQ(strands.point_count(), 6u);
  for (size_t i = 0; i < 6; ++i) expect_vec3_eq(strands.points[i], content.points[i]);
}

TEST(CyHairLoader, UsesDefaultSegmentsWithoutSegmentsArray) {
  CyHairContent content;
  content.strand_count = 2;
  content.default_segments = 2;
  content.points = {{0, 0, 0}, {0, 1, 0}, {0, 2, 0}, {1, 0, 0}, {1, 1, 0}, {1, 2, 0}};
  const Strands strands = parse_cyhair(make_cyhair(content));
  EXPECT_EQ(strands.offsets, (std::vector<uint32_t>{0, 3, 6}));
  EXPECT_EQ(strands.segment_count(), 4u);
  expect_vec3_eq(strands.points[5], {1.0f, 0.0f, 2.0f});  // exact, see above
}

TEST(CyHairLoader, DefaultSegmentsZeroGivesOnePointStrands) {
  CyHairContent content;
  content.strand_count = 3;
  content.points = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  const Strands strands = parse_cyhair(make_cyhair(content));
  EXPECT_EQ(strands.offsets, (std::vector<uint32_t>{0, 1, 2, 3}));
  EXPECT_EQ(strands.segment_count(), 0u);
}

TEST(CyHairLoader, FallsBackToOptionsForUnusableDefaults) {
  CyHairContent content = three_strand_cyhair();
  content.default_thickness = 0.0f;
  content.default_transparency = kNan;
  content.default_color = {kNan, 0.0f, 0.0f};
  HairLoadOptions options;
  options.default_radius = 3e-5f;
  options.default_opacity = 0.5f;
  const Strands strands = parse_cyhair(make_cyhair(content), options);
  EXPECT_EQ(strands.radius, std::vector<float>(6, 3e-5f));
  EXPECT_EQ(strands.opacity, std::vector<float>(6, 0.5f));
  EXPECT_TRUE(strands.color.empty());
  content.default_thickness = -1.0f;  // negative is just as unusable
  EXPECT_EQ(parse_cyhair(make_cyhair(content), options).radius, std::vector<float>(6, 3e-5f));
}

TEST(CyHairLoader, RejectsEveryTruncatedPrefix) {
  CyHairContent content = three_strand_cyhair();
  content.thickness.assign(6, 0.1f);
  content.transparency.assign(6, 0.2f);
  content.colors.assign(6, glm::vec3(0.3f));
  expect_every_prefix_rejected(make_cyhair(content), [](const uint8_t* data, size_t size) {
    hs::io::parse_cyhair(data, size, "cut.hair");
  });
}

TEST(CyHairLoader, RejectsBadSignature) {
  ByteWriter writer{make_cyhair(three_strand_cyhair())};
  writer.bytes[3] = 'X';
  const std::string message = error_message(Status::Io, [&] { parse_cyhair(writer.bytes); });
  EXPECT_NE(message.find("signature"), std::string::npos) << message;
}

TEST(CyHairLoader, RejectsMissingPointsArray) {
  CyHairContent content;
  content.strand_count = 0;
  ByteWriter writer{make_cyhair(content)};
  writer.patch_u32(kHairFlags, 0);
  const std::string message = error_message(Status::Io, [&] { parse_cyhair(writer.bytes); });
  EXPECT_NE(message.find("points"), std::string::npos) << message;
}

TEST(CyHairLoader, RejectsPointCountMismatch) {
  // Segments array: 3 + 1 + 2 = 6 points; claim 5 (and drop a point so the file size matches).
  CyHairContent content = three_strand_cyhair();
  content.points.pop_back();
  std::string message = error_message(Status::Io, [&] { parse_cyhair(make_cyhair(content)); });
  EXPECT_NE(message.find("6"), std::string::npos) << message;
  EXPECT_NE(message.find("numPoints is 5"), std::string::npos) << message;
  // defaultSegments: 2 strands x 3 points = 6, but 5 points stored.
  content.segments.clear();
  content.strand_count = 2;
  content.default_segments = 2;
  message = error_message(Status::Io, [&] { parse_cyhair(make_cyhair(content)); });
  EXPECT_NE(message.find("= 6"), std::string::npos) << message;
  EXPECT_NE(message.find("numPoints is 5"), std::string::npos) << message;
}

TEST(CyHairLoader, RejectsHugeCountsBeforeAllocating) {
  // Without a point limit, only the file-size checks stand between these headers and huge
  // allocations (which would surface as OutOfMemory, not Io).
  HairLoadOptions options;
  options.max_points = std::numeric_limits<uint64_t>::max();
  const std::vector<uint8_t> good = make_cyhair(three_strand_cyhair());
  {
    ByteWriter writer{good};
    writer.patch_u32(kHairStrandCount, 1u << 31);
    const std::string message = error_message(Status::Io, [&] { parse_cyhair(writer.bytes, options); });
    EXPECT_NE(message.find(std::to_string(good.size()) + " bytes"), std::string::npos) << message;
  }
  {
    ByteWriter writer{good};
    writer.patch_u32(kHairPointCount, 1u << 31);
    error_message(Status::Io, [&] { parse_cyhair(writer.bytes, options); });
  }
  {
    // No segments array: 2^31 strands x 1 point must agree with numPoints, which the file
    // cannot hold either.
    CyHairContent content;
    content.strand_count = 1;
    content.points = {{0, 0, 0}};
    ByteWriter writer{make_cyhair(content)};
    writer.patch_u32(kHairStrandCount, 1u << 31);
    error_message(Status::Io, [&] { parse_cyhair(writer.bytes, options); });
    writer.patch_u32(kHairPointCount, 1u << 31);
    error_message(Status::Io, [&] { parse_cyhair(writer.bytes, options); });
  }
}

TEST(CyHairLoader, RejectsNanCoordinateAndTransparency) {
  CyHairContent content = three_strand_cyhair();
  content.points[3].z = kNan;
  error_message(Status::InvalidArgument, [&] { parse_cyhair(make_cyhair(content)); });
  content = three_strand_cyhair();
  content.transparency.assign(6, 0.0f);
  content.transparency[1] = kNan;
  error_message(Status::InvalidArgument, [&] { parse_cyhair(make_cyhair(content)); });
}

TEST(CyHairLoader, RefusesMoreThanMaxPoints) {
  HairLoadOptions options;
  options.max_points = 5;
  error_message(Status::OutOfMemory, [&] { parse_cyhair(make_cyhair(three_strand_cyhair()), options); });
}

// ---------------------------------------------------------------------------------------------
// Files

TEST(HairFiles, LoadsBothFormatsFromDiskByExtension) {
  const std::string tfx_path = write_file(temp_path(".TFX"), make_tfx(two_strand_tfx()));
  const std::string hair_path = write_file(temp_path(".Hair"), make_cyhair(three_strand_cyhair()));
  const Strands tfx = hs::io::load_hair_file(tfx_path);
  EXPECT_EQ(tfx.offsets, (std::vector<uint32_t>{0, 3, 6}));
  expect_vec3_eq(tfx.points[0], {1.0f, -3.0f, 2.0f});  // exact, as in TfxLoader
  const Strands hair = hs::io::load_hair_file(hair_path);
  EXPECT_EQ(hair.offsets, (std::vector<uint32_t>{0, 3, 4, 6}));
  EXPECT_EQ(hs::io::load_tfx(tfx_path).points, tfx.points);
  EXPECT_EQ(hs::io::load_cyhair(hair_path).points, hair.points);
}

TEST(HairFiles, MissingFileIsIoWithPath) {
  const std::string path = (std::filesystem::path(HS_TEST_TMP_DIR) / "no_such_dir" / "missing.tfx").string();
  const std::string message = error_message(Status::Io, [&] { hs::io::load_hair_file(path); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find(std::strerror(ENOENT)), std::string::npos) << message;
  error_message(Status::Io, [&] { hs::io::load_cyhair(path + ".hair"); });
}

TEST(HairFiles, DirectoryIsIo) {
  const std::filesystem::path dir = temp_path(".hair");
  std::filesystem::create_directories(dir);
  error_message(Status::Io, [&] { hs::io::load_hair_file(dir.string()); });
}

TEST(HairFiles, UnknownExtensionIsInvalidArgument) {
  const std::string message =
      error_message(Status::InvalidArgument, [] { hs::io::load_hair_file("groom.abc"); });
  EXPECT_NE(message.find(".abc"), std::string::npos) << message;
  error_message(Status::InvalidArgument, [] { hs::io::load_hair_file("no_extension"); });
}

TEST(HairFiles, TruncatedFilesOnDiskAreIo) {
  const std::vector<uint8_t> tfx = make_tfx(two_strand_tfx());
  const std::vector<uint8_t> hair = make_cyhair(three_strand_cyhair());
  // Cut inside the header and inside the data.
  for (size_t keep : {size_t(0), size_t(100), tfx.size() - 1}) {
    const std::string path = write_file(temp_path(".tfx"), {tfx.begin(), tfx.begin() + std::ptrdiff_t(keep)});
    error_message(Status::Io, [&] { hs::io::load_tfx(path); });
  }
  for (size_t keep : {size_t(0), size_t(64), hair.size() - 1}) {
    const std::string path =
        write_file(temp_path(".hair"), {hair.begin(), hair.begin() + std::ptrdiff_t(keep)});
    error_message(Status::Io, [&] { hs::io::load_cyhair(path); });
  }
}

TEST(HairFiles, MaxPointsRefusedFromDisk) {
  const std::string path = write_file(temp_path(".tfx"), make_tfx(two_strand_tfx()));
  HairLoadOptions options;
  options.max_points = 5;
  error_message(Status::OutOfMemory, [&] { hs::io::load_hair_file(path, options); });
}

TEST(HairFiles, RejectsBadOptions) {
  const std::vector<uint8_t> bytes = make_tfx(two_strand_tfx());
  HairLoadOptions options;
  options.default_opacity = 1.5f;
  error_message(Status::InvalidArgument, [&] { parse_tfx(bytes, options); });
  options = {};
  options.default_radius = -1.0f;
  error_message(Status::InvalidArgument, [&] { parse_tfx(bytes, options); });
}

TEST(HairFiles, LoadsSintel) {
  const char* override_dir = std::getenv("HS_SHARED_DATA");
  const std::filesystem::path dir = override_dir && *override_dir ? override_dir : HS_SHARED_DATA_DIR;
  const std::filesystem::path path = dir / "sintel" / "sintel_hair.tfx";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "Sintel data not found at " << path;

  const Strands strands = hs::io::load_hair_file(path.string());
  EXPECT_EQ(strands.strand_count(), 11400u);
  EXPECT_EQ(strands.point_count(), 182400u);
  EXPECT_EQ(strands.segment_count(), 171000u);
  glm::vec3 lo(std::numeric_limits<float>::max());
  glm::vec3 hi(-std::numeric_limits<float>::max());
  for (const glm::vec3& p : strands.points) {
    ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  // A head of hair in metres: each extent is tens of centimetres (about 0.22 x 0.26 x 0.28 here),
  // so 0.1..1.0 m catches a unit or axis mix-up without pinning the groom.
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_GT(hi[axis] - lo[axis], 0.1f) << "axis " << axis;
    EXPECT_LT(hi[axis] - lo[axis], 1.0f) << "axis " << axis;
  }
  // The hair sits on a standing character's head, about 1.40 to 1.67 m up; 0.1 m of slack either
  // way still fails if Y-up was not turned into Z-up (z would then be within +-0.14 m of 0).
  EXPECT_GT(lo.z, 1.3f);
  EXPECT_LT(lo.z, 1.5f);
  EXPECT_GT(hi.z, 1.6f);
  EXPECT_LT(hi.z, 1.8f);
}

}  // namespace
