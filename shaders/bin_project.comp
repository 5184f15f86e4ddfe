// Setup pass "project": every strand point into the raster, by the CPU's own functions
// (projection_shared.h): light_point for a light view (cpu/segment_raster.cpp), camera_point for
// the camera (cpu/camera_view.cpp).
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_control_flow_attributes : require
#include "bin_common.glsl"
#include "projection_shared.h"

layout(local_size_x = 256) in;

layout(std430, set = 0, binding = HS_BINDING_STRAND_POINTS) readonly buffer StrandPointsBuffer {
  GpuStrandPoint strand_points[];
};
layout(std430, set = 0, binding = HS_BINDING_POINTS) writeonly buffer PointsBuffer { GpuPoint points[]; };

void main() {
  const uint i = dispatch_index();
  if (i >= projection.point_count) return;
  const GpuStrandPoint sp = strand_points[i];
  const vec3 world = vec3(sp.x, sp.y, sp.z);
  const bool perspective = projection.perspective != 0u;
  if (projection.mode == HS_PROJECT_LIGHT)
    points[i] = light_point(projection_view(), perspective, projection.scale, projection.center_x,
                            projection.center_y, projection.resolution, projection.near_z, projection.far_z,
                            projection.opacity_scale, world, sp.radius, sp.opacity);
  else
    points[i] = camera_point(projection_view(), perspective, projection.scale, projection.scale_y,
                             projection.offset_x, projection.offset_y, projection.height, projection.flip_y != 0u,
                             projection.near_z, projection.far_z, projection.clip_start, projection.clip_end,
                             projection.opacity_scale, world, sp.radius, sp.opacity);
}
