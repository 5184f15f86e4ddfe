// The dialect of the kernels written once for both backends (shaders/*_shared.h): GLSL syntax that
// also compiles as C++. A shared body uses GLSL's names (abs, floor, floatBitsToUint, ...), `uint`,
// float literals with an `f` suffix (both languages accept them), and these few macros for what the
// two languages spell differently:
//   HS_CONST               constexpr (C++) / const (GLSL), for constants at file scope
//   HS_INLINE              inline (C++) / nothing (GLSL), for functions
//   HS_PRECISE             nothing (C++) / precise (GLSL): no contraction into fused multiply-adds,
//                          so both sides round the same operations (the C++ build never fuses:
//                          CMake compiles every target with -ffp-contract=off)
//   HS_IN(T) name          const T& name (C++) / T name (GLSL), a struct argument
//   HS_OUT(T) name         T& name (C++) / out T name (GLSL), a scalar or struct result
//   HS_INOUT(T) name       T& name (C++) / inout T name (GLSL), one updated in place
//   HS_INOUT_ARRAY         nothing (C++: the array parameter is a pointer) / inout (GLSL): an array
//                          result whose entries the function does not write keep the caller's
//                          values in both languages (a GLSL `out` array would come back undefined)
//   HS_UNROLL              nothing (C++) / [[unroll]] (GLSL), before a loop with constant bounds
//   HS_FOR_K(k, begin, n)  a loop over k in [begin, n) with n <= HS_MAX_K: a plain loop to n in C++;
//                          in GLSL a loop over all HS_MAX_K entries, unrolled, guarded by k < n (no
//                          loop back-edges: llvmpipe in Mesa 22 ends an invocation's loops after
//                          65535 of them, see vulkan/vulkan_check.h)
//   HS_UNROLL              nothing (C++) / [[unroll]] (GLSL), before a loop of constant trip count
//   HS_SHARED_SIZE(T, n)   a static_assert that struct T has its std430 size (C++) / nothing (GLSL)
// Array parameters are written `float name[HS_MAX_K]`: a pointer in C++ (callers pass pointers into
// larger arrays, which the loops above never read past n) and a by-value copy in GLSL.
#ifndef HS_SHARED_LANG_H
#define HS_SHARED_LANG_H

// Clusters, bins or layers a texel holds in registers: the largest K of any method.
#define HS_MAX_K 8

#ifdef __cplusplus

#include <cmath>
#include <cstdint>
#include <cstring>

#define HS_CONST constexpr
#define HS_INLINE inline
#define HS_PRECISE
#define HS_IN(T) const T&
#define HS_OUT(T) T&
#define HS_INOUT(T) T&
#define HS_INOUT_ARRAY
#define HS_UNROLL
#define HS_FOR_K(k, begin, n) for (int k = (begin); k < (n); ++k)
#define HS_UNROLL
// A struct shared with GLSL buffers: its C++ size must be its std430 size.
#define HS_SHARED_SIZE(T, bytes) static_assert(sizeof(T) == (bytes), #T " must match its std430 layout in GLSL");

namespace hs::glsl {

using uint = uint32_t;

// GLSL's built-ins on scalars, with GLSL's definitions (min(x, y) is y < x ? y : x).
inline float abs(float x) { return std::fabs(x); }
inline int abs(int x) { return x < 0 ? -x : x; }
inline float sqrt(float x) { return std::sqrt(x); }
inline float exp(float x) { return std::exp(x); }
inline float floor(float x) { return std::floor(x); }
inline float ceil(float x) { return std::ceil(x); }
inline float pow(float x, float y) { return std::pow(x, y); }
inline float min(float x, float y) { return y < x ? y : x; }
inline float max(float x, float y) { return x < y ? y : x; }
inline int min(int x, int y) { return y < x ? y : x; }
inline int max(int x, int y) { return x < y ? y : x; }
inline bool isnan(float x) { return std::isnan(x); }
inline bool isinf(float x) { return std::isinf(x); }
inline uint floatBitsToUint(float x) {
  uint u;
  std::memcpy(&u, &x, sizeof u);
  return u;
}
inline float uintBitsToFloat(uint u) {
  float x;
  std::memcpy(&x, &u, sizeof x);
  return x;
}

}  // namespace hs::glsl

#else  // GLSL

#define HS_CONST const
#define HS_INLINE
#define HS_PRECISE precise
#define HS_IN(T) T
#define HS_OUT(T) out T
#define HS_INOUT(T) inout T
#define HS_INOUT_ARRAY inout
#define HS_UNROLL [[unroll]]
#define HS_FOR_K(k, begin, n) [[unroll]] for (int k = (begin); k < HS_MAX_K; ++k) if (k < (n))
#define HS_UNROLL [[unroll]]
#define HS_SHARED_SIZE(T, bytes)

#endif

#endif  // HS_SHARED_LANG_H
