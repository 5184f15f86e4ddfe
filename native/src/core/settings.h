// Settings shared by every shadow method and both backends. Names match the C API's
// hsContextSet{Int,Float} parameter names; ranges, units and descriptions are in the one table
// of core/params.cpp, which reads its defaults from these initialisers.
#pragma once

#include <cstdint>

namespace hs {

struct Settings {
  int shadow_resolution = 1024;     // texels per side of a light view ("shadow_resolution")
  int clusters = 4;                 // K for dc / dc-fused ("clusters")
  int uniform_bins = 8;             // N for uniform ("uniform_bins"), the paper's 2K
  int osm_slices = 64;              // N for osm ("osm_slices")
  int dom_layers = 4;               // K for dom ("dom_layers"), Unreal uses 4
  float dom_exponent = 3.1f;        // Unreal's LayerDistribution 0.5 -> exponent 3.1 ("dom_exponent")
  float kernel_width = 0.75f;       // Gaussian sigma of the strand prefilter, in texels ("kernel_width")
  float receiver_bias = 0.002f;     // subtracted from a receiver's normalised depth ("receiver_bias")
  float mesh_bias = 0.01f;          // meshes occlude from this far behind their surface ("mesh_bias"), so
                                    // a surface does not shadow itself (normalised depth)
  float init_scale = 1.0f;          // dc initial centres scaled toward z_min; the paper's variant is 0.25
  int occ_words = 8;                // occ: occupancy bits over the texel's [z_min, z_max], in words of 32
                                    // ("occ_words": 8 = 256 bits)
  int occ_slabs = 6;                // occ: slabs of optical depth over the same range ("occ_slabs")
  float occ_threshold = 0.25f;      // occ: a fragment sets its bit when b > this x the texel's largest b
  int avsm_nodes = 8;               // avsm: (depth, T) nodes per texel ("avsm_nodes")
  int moment_pairs = 4;             // moments: power moments besides the zeroth, in pairs ("moment_pairs":
                                    // 2, 3, 4 = 4, 6, 8 moments)
  float moment_bias = 1e-6f;        // moments: blend toward MBOIT's bias vector ("moment_bias")
  float moment_overestimation = 0.25f;  // moments: beta between the lower (0) and upper (1) bound
  int fom_coefficients = 5;         // fom: Fourier terms (cos, sin pairs) besides the constant one
  // dc-plus: the DC family's choices ("dcplus_*"); the defaults are the recommended combination.
  int dcplus_clusters = 8;          // K
  int dcplus_init = 1;              // initial centres: 0 uniform cells (the paper), 1 weight quantiles
  int dcplus_init_slices = 64;      // slices of the global-depth histogram the quantiles come from
  int dcplus_lloyd_steps = 2;       // k-means steps, one geometry pass each
  int dcplus_reconstruction = 1;    // 0 the paper's ramp over mu +- sqrt(3) sigma (+ histogram pass),
                                    // 1 a Gaussian CDF per cluster
  int dcplus_storage = 1;           // 0 fp32, 1 q16 (unorm16 mu and sigma in [z_min, z_max], fp16 W)
  int dcplus_occupancy = 2;         // 0 none, 1 64 equal occupancy cells over [z_min, z_max], 2 front cells
  float opacity_scale = 1.0f;       // multiplies every strand opacity ("opacity_scale")
  float resolve_cutoff = 6.0f;  // the camera view's resolve skips a hair fragment whose optical
                                    // depth from the camera exceeds this: its weight is below exp(-cutoff)
                                    // and so is what it can change in the pixel (DESIGN.md, "Camera view");
                                    // 0 = off, every fragment to exp(-14), the image before the setting
  int threads = 0;                  // 0 = all cores ("threads"); results never depend on it
  int64_t memory_limit_mb = 4096;   // refuse a build whose buffers exceed this ("memory_limit_mb")
};

// Range ends the parameter table (core/params.cpp) shares with code that sizes by them.
constexpr int kMinShadowResolution = 8;
constexpr int kMaxShadowResolution = 16384;
constexpr int kMaxClusters = 8;
constexpr int kMaxSlices = 256;
constexpr int kMaxOccWords = 8;  // 256 bits
constexpr int kMaxOccSlabs = 16;
constexpr int kMaxAvsmNodes = 16;
constexpr int kMaxMomentPairs = 4;  // 8 moments
constexpr int kMaxFomCoefficients = 16;
constexpr int kMaxInitSlices = 64;        // dc-plus: the quantile histogram's slices

}  // namespace hs
