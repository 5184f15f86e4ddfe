# One static library per layer of native/src, each compiled against an include view that holds
# only the layers it may include: a directory of symbolic links in the build tree
# (layers/<view>/<layer> -> native/src/<layer>). Every #include names its layer
# ("shadow/method.h"), so an include of a layer outside the view finds no file and fails to
# compile; the layers cannot grow a wrong-way dependency by accident.
#
#   hs_layer(<target> <dir> SEES <layer>...)
#       a static library of native/src/<dir>/*.cpp that may include the listed layers
#   hs_layer_view(<target> <view> SEES <layer>...)
#       the same include view for an existing target (the shared library, the CLI)
# Every view also sees shaders/, whose *_shared.h headers (kernels and layouts compiled as both C++
# and GLSL) sit below every layer.

get_filename_component(HS_SOURCE_ROOT "${CMAKE_CURRENT_LIST_DIR}/.." ABSOLUTE)

function(hs_layer_view target view)
  cmake_parse_arguments(ARG "" "" "SEES" ${ARGN})
  set(dir "${CMAKE_BINARY_DIR}/layers/${view}")
  file(REMOVE_RECURSE "${dir}")
  file(MAKE_DIRECTORY "${dir}")
  foreach(layer IN LISTS ARG_SEES)
    if(EXISTS "${HS_SOURCE_ROOT}/native/src/${layer}")
      file(CREATE_LINK "${HS_SOURCE_ROOT}/native/src/${layer}" "${dir}/${layer}" SYMBOLIC)
    endif()
  endforeach()
  target_include_directories(${target} PRIVATE "${dir}" "${HS_SOURCE_ROOT}/shaders")
endfunction()

function(hs_layer target dir)
  file(GLOB sources CONFIGURE_DEPENDS "${HS_SOURCE_ROOT}/native/src/${dir}/*.cpp")
  add_library(${target} STATIC ${sources})
  hs_layer_view(${target} ${dir} ${ARGN})
  target_link_libraries(${target} PRIVATE hs_warnings)
  set_target_properties(${target} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
endfunction()
