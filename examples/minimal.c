/* minimal.c: the smallest complete use of the Hairshadow C API, in plain C.
 *
 * Builds a sheet of 64 parallel strands, lights it with a sun from above, builds the density
 * clustering visibility map and asks for the transmittance just above and just below the sheet.
 * Exit status 0 when V above is 1 and V below is in (0, 1), so ctest runs it as a test. */
#include <stdio.h>
#include <string.h>

#include "hairshadow.h"

static int check(HSStatus status, const char* what) {
  if (status == HS_OK) return 1;
  const char* message = NULL;
  hsGetLastError(&message);
  fprintf(stderr, "%s failed (%d): %s\n", what, (int)status, message);
  return 0;
}

int main(void) {
  enum { STRANDS = 64, POINTS_PER_STRAND = 9 };
  static float points[STRANDS * POINTS_PER_STRAND][3];
  static uint32_t offsets[STRANDS + 1];
  for (int s = 0; s < STRANDS; ++s) {
    offsets[s] = s * POINTS_PER_STRAND;
    for (int i = 0; i < POINTS_PER_STRAND; ++i) {
      points[s * POINTS_PER_STRAND + i][0] = -0.5f + (float)i / (POINTS_PER_STRAND - 1); /* along x */
      points[s * POINTS_PER_STRAND + i][1] = -0.5f + (float)s / (STRANDS - 1);           /* spaced in y */
      points[s * POINTS_PER_STRAND + i][2] = 0.0f;                                       /* the sheet is z = 0 */
    }
  }
  offsets[STRANDS] = STRANDS * POINTS_PER_STRAND;

  HSContext ctx = NULL;
  if (!check(hsContextCreate("cpu", &ctx), "hsContextCreate")) return 1;

  HSHairDesc hair;
  memset(&hair, 0, sizeof hair); /* a zero transform means identity */
  hair.points = (HSBuffer){points, sizeof points[0], STRANDS * POINTS_PER_STRAND, HS_FORMAT_FLOAT3, 0};
  hair.strand_offsets = (HSBuffer){offsets, sizeof offsets[0], STRANDS + 1, HS_FORMAT_UINT32, 0};
  hair.default_radius = 0.002f;
  hair.default_opacity = 0.8f;
  HSLightDesc sun;
  memset(&sun, 0, sizeof sun);
  sun.type = HS_LIGHT_SUN;
  sun.direction[2] = -1.0f; /* light travels down */
  sun.color[0] = sun.color[1] = sun.color[2] = 1.0f;
  sun.power = 3.0f;

  HSVisibility vis = NULL;
  int ok = check(hsContextAddHair(ctx, &hair, NULL), "hsContextAddHair") &&
           check(hsContextAddLight(ctx, &sun, NULL), "hsContextAddLight") &&
           check(hsContextSetInt(ctx, "shadow_resolution", 256), "hsContextSetInt") &&
           check(hsBuildVisibility(ctx, 0, "dc", &vis), "hsBuildVisibility");
  float receivers[2][3] = {{0.01f, 0.003f, 0.05f}, {0.01f, 0.003f, -0.05f}}; /* above and below */
  float v[2] = {0.0f, 0.0f};
  HSStats stats;
  if (ok) {
    HSBuffer where = {receivers, 0, 2, HS_FORMAT_FLOAT3, 0};
    ok = check(hsVisibilityEvaluate(vis, &where, v, 1), "hsVisibilityEvaluate") &&
         check(hsVisibilityGetStats(vis, &stats), "hsVisibilityGetStats");
  }
  if (ok) {
    printf("hairshadow %s: V above the sheet %.4f, below %.4f (%s, %d passes, %.2f ms)\n", hsGetVersionString(), v[0],
           v[1], stats.method, stats.geometry_passes, stats.build_ms);
    ok = v[0] == 1.0f && v[1] > 0.0f && v[1] < 1.0f;
  }
  hsVisibilityRelease(vis);
  hsContextRelease(ctx);
  return ok ? 0 : 1;
}
