// The paper's claim on real hair: on the Sintel groom (11,400 strands, 171,000 segments), density
// clustering with K = 4 is closer to the exact visibility than a uniform 8-bin histogram, and
// every method keeps the exact total behind the hair. Skipped when the shared data is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "io/hair_files.h"
#include "shadow/method.h"
#include "shadow/visibility_map.h"
#include "test_scenes.h"

namespace {

using hs::Method;

std::filesystem::path sintel_path() {
  const char* override_dir = std::getenv("HS_SHARED_DATA");
  const std::filesystem::path dir = override_dir && *override_dir ? override_dir : HS_SHARED_DATA_DIR;
  return dir / "sintel" / "sintel_hair.tfx";
}

TEST(Sintel, DcBeatsUniformAgainstExact) {
  const std::filesystem::path path = sintel_path();
  if (!std::filesystem::exists(path))
    GTEST_SKIP() << "Sintel data not found at " << path << " (set HS_SHARED_DATA to the shared data folder)";
  hs::io::HairLoadOptions options;
  options.up = hs::io::UpAxis::Y;
  const hs::Strands hair = hs::io::load_tfx(path.string(), options);
  ASSERT_EQ(hair.segment_count(), 171000u);

  // A sun from above, in front and to the side (Z up), at 512^2, the library's default filter.
  const hs::Light light = hs_test::sun(glm::normalize(glm::vec3(0.4f, 0.6f, -1.0f)));
  hs::Settings st;
  st.shadow_resolution = 512;
  ASSERT_EQ(st.clusters, 4);
  ASSERT_EQ(st.uniform_bins, 8);  // the paper's comparison: K = 4 clusters against 2K = 8 bins

  const std::vector<glm::vec3> receivers = hs_test::segment_midpoints(hair);
  const hs::VisibilityMap exact = hs_test::build(hair, light, st, Method::Exact);
  const std::vector<float> v_exact = hs_test::transmittance(exact, receivers);
  double mean_v = 0.0;
  for (float v : v_exact) mean_v += v;
  mean_v /= double(v_exact.size());
  std::printf("[ sintel  ] %zu receivers, mean exact V %.4f, %llu fragments per pass\n", receivers.size(),
              mean_v, (unsigned long long)exact.stats.fragments);
  ASSERT_GT(mean_v, 0.05);  // the hair is neither fully lit nor black: the comparison means something
  ASSERT_LT(mean_v, 0.95);

  double mae[4] = {};
  const Method methods[4] = {Method::Dc, Method::DcFused, Method::Uniform, Method::Osm};
  for (int m = 0; m < 4; ++m) {
    SCOPED_TRACE(hs::method_name(methods[m]));
    const hs::VisibilityMap map = hs_test::build(hair, light, st, methods[m]);
    const std::vector<float> v = hs_test::transmittance(map, receivers);
    for (size_t i = 0; i < v.size(); ++i) mae[m] += std::fabs(double(v[i]) - double(v_exact[i]));
    mae[m] /= double(v.size());
    // The total behind all hair is exact on every texel: the same b values summed in float in
    // another order (texels hold up to a few hundred fragments): 1e-4 relative, 1e-7 for T ~ 0.
    int bad = 0;
    for (int y = 0; y < st.shadow_resolution; ++y)
      for (int x = 0; x < st.shadow_resolution; ++x) {
        const float Te = exact.texel_optical_depth(x, y, 2.0f), Tm = map.texel_optical_depth(x, y, 2.0f);
        if (!(std::fabs(Tm - Te) <= 1e-4f * Te + 1e-7f) && bad++ < 5)
          ADD_FAILURE() << "texel " << x << "," << y << ": total " << Tm << " vs exact " << Te;
      }
    EXPECT_EQ(bad, 0);
    std::printf("[ sintel  ] %-9s mean |V - V_exact| = %.5f  (%.1f ms build)\n", hs::method_name(methods[m]),
                mae[m], map.stats.build_ms);
  }
  // The paper's claim (section 5): 4-means clustering beats the uniform 8-bin histogram.
  EXPECT_LT(mae[0], mae[2]) << "dc " << mae[0] << " vs uniform-8 " << mae[2];
  EXPECT_LT(mae[1], mae[2]) << "dc-fused " << mae[1] << " vs uniform-8 " << mae[2];
}

}  // namespace
