// Setup pass "project": every strand point into the raster, as the host's projection does it
// (LightView::project and SegmentRaster's project_for_light for a light; renderer.cpp's
// camera_hair_raster for the camera), with the same arithmetic in the same order (precise: no
// fused multiply-adds; glm's matrix product is (c0 x + c1 y) + (c2 z + c3 w)).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_STRAND_POINTS) readonly buffer StrandPointsBuffer {
  GpuStrandPoint strand_points[];
};
layout(std430, set = 0, binding = HS_BINDING_POINTS) writeonly buffer PointsBuffer { GpuPoint points[]; };

vec4 column(int c) {
  return vec4(projection.view[4 * c], projection.view[4 * c + 1], projection.view[4 * c + 2],
              projection.view[4 * c + 3]);
}

void main() {
  const uint i = dispatch_index();
  if (i >= projection.point_count) return;
  const GpuStrandPoint sp = strand_points[i];
  precise vec4 q = (column(0) * sp.x + column(1) * sp.y) + (column(2) * sp.z + column(3));
  GpuPoint p;
  precise float opacity = sp.opacity * projection.opacity_scale;
  p.opacity = min(1.0, opacity);
  const bool perspective = projection.perspective != 0u;
  if (projection.mode == HS_PROJECT_LIGHT) {
    precise float z = -q.z;
    precise float x = q.x, y = q.y;
    precise float inv_z = 1.0;
    if (perspective) {
      if (z <= 0.0) {  // behind the light: off the map
        p.x = -1e30, p.y = -1e30, p.depth = 0.0, p.inv_z = 0.0, p.width = 0.0;
        points[i] = p;
        return;
      }
      inv_z = 1.0 / z;
      x *= inv_z;
      y *= inv_z;
    }
    precise float half_res = 0.5 * float(projection.resolution);
    precise float sx = (x - projection.center_x) * projection.scale + half_res;
    precise float sy = (y - projection.center_y) * projection.scale + half_res;
    precise float depth = (z - projection.near_z) / (projection.far_z - projection.near_z);
    precise float texels_per_unit = perspective ? projection.scale * inv_z : projection.scale;
    precise float width = 2.0 * sp.radius * texels_per_unit;
    p.x = sx, p.y = sy, p.depth = depth, p.inv_z = inv_z, p.width = width;
  } else {
    precise float z = -q.z;
    if (z < projection.clip_start || z > projection.clip_end) {
      // Outside the clip range: off-raster, so its segments are not drawn (not clipped).
      p.x = -1e30, p.y = -1e30, p.depth = 0.0, p.inv_z = 1.0, p.width = 0.0, p.opacity = 0.0;
      points[i] = p;
      return;
    }
    precise float px = perspective ? q.x / z : q.x, py = perspective ? q.y / z : q.y;
    precise float x = px * projection.scale + projection.offset_x;
    precise float y = py * projection.scale_y + projection.offset_y;
    precise float flipped = float(projection.height) - y;
    precise float depth = (z - projection.near_z) / (projection.far_z - projection.near_z);
    precise float inv_z = perspective ? 1.0 / z : 1.0;
    precise float width = 2.0 * sp.radius * projection.scale * inv_z;
    p.x = x, p.y = projection.flip_y != 0u ? flipped : y, p.depth = depth, p.inv_z = inv_z, p.width = width;
  }
  points[i] = p;
}
