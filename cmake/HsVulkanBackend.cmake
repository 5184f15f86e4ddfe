# The Vulkan compute backend's build around its layer target (hs_vulkan, made by hs_layer with the
# sources of native/src/vulkan): the embedded shaders and the Vulkan headers. No link to libvulkan:
# the loader is opened with dlopen at run time (native/src/vulkan/vulkan_loader.cpp), so the
# library still loads where Vulkan is absent.
#
#   hs_add_vulkan_backend(<target>)

get_filename_component(HS_SOURCE_ROOT "${CMAKE_CURRENT_LIST_DIR}/.." ABSOLUTE)
set(HS_SHADER_DIR "${HS_SOURCE_ROOT}/shaders")
include("${CMAKE_CURRENT_LIST_DIR}/HsGlslShaders.cmake")

function(hs_add_vulkan_backend target)
  if(TARGET Vulkan::Headers)
    target_link_libraries(${target} PRIVATE Vulkan::Headers)
  else()
    target_include_directories(${target} PRIVATE ${Vulkan_INCLUDE_DIRS})
  endif()
  target_link_libraries(${target} PUBLIC ${CMAKE_DL_LIBS})
  target_compile_definitions(${target} PUBLIC HS_HAVE_VULKAN=1)

  # One entry per pipeline: name, source, permutation defines.
  hs_glsl_shader(${target} bin_project bin_project.comp)
  hs_glsl_shader(${target} bin_count bin_tiles.comp)
  hs_glsl_shader(${target} bin_fill bin_tiles.comp DEFINES HS_FILL)
  hs_glsl_shader(${target} bin_offsets bin_offsets.comp)
  hs_glsl_shader(${target} bin_sort bin_sort.comp)
  hs_glsl_shader(${target} mesh_setup mesh_setup.comp)
  hs_glsl_shader(${target} mesh_raster mesh_raster.comp)
  hs_glsl_shader(${target} depth_range depth_range.comp)
  hs_glsl_shader(${target} cluster_means cluster_means.comp)
  hs_glsl_shader(${target} cluster_means_fused cluster_means.comp DEFINES HS_FUSED)
  hs_glsl_shader(${target} means means.comp)
  hs_glsl_shader(${target} cluster_spread cluster_spread.comp)
  hs_glsl_shader(${target} bins bins.comp)
  hs_glsl_shader(${target} bins_fused bins.comp DEFINES HS_FUSED)
  hs_glsl_shader(${target} histogram histogram.comp)
  hs_glsl_shader(${target} uniform_histogram uniform_histogram.comp)
  hs_glsl_shader(${target} osm_slices osm_slices.comp)
  hs_glsl_shader(${target} dom_front dom_front.comp)
  hs_glsl_shader(${target} dom_layers dom_layers.comp)
  hs_glsl_shader(${target} depth_map depth_map.comp)
  hs_glsl_shader(${target} exact_count exact_count.comp)
  hs_glsl_shader(${target} exact_fill exact_fill.comp)
  hs_glsl_shader(${target} exact_sort exact_sort.comp)
  hs_glsl_shader(${target} exact_sort_f64 exact_sort.comp DEFINES HS_FLOAT64)
  # The camera resolve per shadow-method family of the lights' maps (camera_shading.glsl).
  hs_glsl_shader(${target} camera_resolve_bins camera_resolve.comp DEFINES HS_LOOKUP_BINS)
  hs_glsl_shader(${target} camera_resolve_uniform camera_resolve.comp DEFINES HS_LOOKUP_UNIFORM)
  hs_glsl_shader(${target} camera_resolve_dom camera_resolve.comp DEFINES HS_LOOKUP_DOM)
  hs_glsl_shader(${target} camera_resolve_depth camera_resolve.comp DEFINES HS_LOOKUP_DEPTH)
  hs_glsl_shader(${target} camera_resolve_exact camera_resolve.comp DEFINES HS_LOOKUP_EXACT)
  hs_glsl_shader(${target} loop_probe loop_probe.comp)
  hs_glsl_shader_table(${target})
endfunction()
