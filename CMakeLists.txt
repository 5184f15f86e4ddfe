cmake_minimum_required(VERSION 3.22)
project(hairshadow VERSION 0.1.0 LANGUAGES C CXX)

# ---------------------------------------------------------------------------------------------
# Options (one prefix: HS_)
option(HS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HS_BUILD_CLI "Build the hairshadow command line" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Sanitizer and fuzzing trees (docs/RELIABILITY.md; `make sanitize`, `make tsan`, `make fuzz`):
# HS_SANITIZE applies to every target, e.g. "address,undefined" or "thread". HS_BUILD_FUZZERS adds
# the libFuzzer targets in fuzz/ (clang only) and instruments every layer for coverage.
set(HS_SANITIZE "" CACHE STRING "Sanitizers for every target (address,undefined or thread); empty = none")
option(HS_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (needs clang and libfuzzer)" OFF)
if(HS_SANITIZE)
  add_compile_options(-fsanitize=${HS_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${HS_SANITIZE})
  if(HS_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=all)  # a UBSan finding fails the test, not a log line
  endif()
endif()
if(HS_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "HS_BUILD_FUZZERS needs clang (configure with -DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# ---------------------------------------------------------------------------------------------
# Dependencies: Debian 12 packages (scripts/install-deps.sh installs them)
find_package(glm REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenEXR 3.1 CONFIG REQUIRED)
find_package(PNG REQUIRED)
find_package(HWY 1.0 REQUIRED)  # Highway: the CPU rasterizer's SIMD, its target chosen at run time
message(STATUS "hairshadow: glm, oneTBB ${TBB_VERSION}, CLI11, nlohmann_json, OpenEXR ${OpenEXR_VERSION}, libpng, "
               "Highway ${HWY_VERSION} found")

# Warnings live in one interface target so every target gets the same set.
add_library(hs_warnings INTERFACE)
target_compile_options(hs_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wno-missing-field-initializers
  # No fused multiply-adds: the kernels in shaders/*_shared.h round as their GLSL builds (precise) do.
  -ffp-contract=off)

# ---------------------------------------------------------------------------------------------
# The library in layers (docs/DESIGN.md), one static target each, dependencies pointing down:
#   core -> shadow -> io, backend -> cpu, vulkan -> select; backend, io -> render -> api, cli
# A layer compiles against an include view that holds only the layers it may use
# (cmake/HsLayers.cmake), so a wrong-way include fails to compile.
include(cmake/HsLayers.cmake)
hs_layer(hs_core core SEES core)
target_link_libraries(hs_core PUBLIC glm::glm TBB::tbb)
target_compile_definitions(hs_core PUBLIC GLM_FORCE_XYZW_ONLY HS_VERSION_STRING="${PROJECT_VERSION}")
hs_layer(hs_shadow shadow SEES core shadow)
target_link_libraries(hs_shadow PUBLIC hs_core)
hs_layer(hs_io io SEES core shadow io)
target_link_libraries(hs_io PUBLIC hs_shadow nlohmann_json::nlohmann_json PRIVATE OpenEXR::OpenEXR PNG::PNG)
hs_layer(hs_backend backend SEES core shadow backend)
target_link_libraries(hs_backend PUBLIC hs_shadow)
hs_layer(hs_cpu cpu SEES core shadow backend cpu)
target_link_libraries(hs_cpu PUBLIC hs_backend PRIVATE hwy::hwy)
hs_layer(hs_render render SEES core shadow io backend render SHADERS)
target_link_libraries(hs_render PUBLIC hs_backend hs_io)

# ---------------------------------------------------------------------------------------------
# Vulkan compute backend (native/src/vulkan, shaders/): ON by default when the Vulkan headers
# (libvulkan-dev) and glslc are found. The loader is opened at run time, never linked, so the
# library still loads and runs on the CPU where Vulkan is missing.
find_package(Vulkan QUIET)
find_program(HS_GLSLC_EXECUTABLE NAMES glslc HINTS "${Vulkan_GLSLC_EXECUTABLE}")
if(Vulkan_FOUND AND HS_GLSLC_EXECUTABLE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/HsVulkanBackend.cmake)
  set(HS_VULKAN_DEFAULT ON)
else()
  set(HS_VULKAN_DEFAULT OFF)
endif()
option(HS_ENABLE_VULKAN "Build the Vulkan compute backend (needs libvulkan-dev and glslc)" ${HS_VULKAN_DEFAULT})
if(HS_ENABLE_VULKAN)
  if(NOT Vulkan_FOUND OR NOT HS_GLSLC_EXECUTABLE)
    message(FATAL_ERROR "HS_ENABLE_VULKAN is ON but the Vulkan headers or glslc are missing "
                        "(Debian: apt-get install libvulkan-dev glslc), or configure with -DHS_ENABLE_VULKAN=OFF")
  endif()
  include(cmake/HsVulkanBackend.cmake)
  hs_layer(hs_vulkan vulkan SEES core shadow backend vulkan)
  target_link_libraries(hs_vulkan PUBLIC hs_backend)
  hs_add_vulkan_backend(hs_vulkan)
  message(STATUS "hairshadow: Vulkan backend ON (Vulkan headers ${Vulkan_VERSION}, ${HS_GLSLC_EXECUTABLE})")
else()
  message(STATUS "hairshadow: Vulkan backend OFF (Vulkan headers found: ${Vulkan_FOUND}, glslc: ${HS_GLSLC_EXECUTABLE}); "
                 "CPU backend only")
endif()

# Backend selection by name, with the CPU as the fallback of a device backend.
hs_layer(hs_select select SEES core shadow backend cpu vulkan select)
target_link_libraries(hs_select PUBLIC hs_backend PRIVATE hs_cpu $<TARGET_NAME_IF_EXISTS:hs_vulkan>)

# Every layer, for the tests and benchmarks, which exercise internals directly.
add_library(hs_all INTERFACE)
target_link_libraries(hs_all INTERFACE hs_render hs_select hs_cpu $<TARGET_NAME_IF_EXISTS:hs_vulkan>)
target_include_directories(hs_all INTERFACE native/src native/include shaders)

# The shared library exports the C API only (hidden visibility plus a version script).
file(GLOB HS_API_SOURCES CONFIGURE_DEPENDS native/src/api/*.cpp)
add_library(hairshadow SHARED ${HS_API_SOURCES})
target_link_libraries(hairshadow PRIVATE hs_render hs_select hs_warnings)
hs_layer_view(hairshadow api SEES core shadow io backend render select api)
target_include_directories(hairshadow PUBLIC native/include)
target_compile_definitions(hairshadow PRIVATE HS_BUILDING_LIBRARY)
set_target_properties(hairshadow PROPERTIES
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_options(hairshadow PRIVATE
  "-Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/native/src/api/export.map" -Wl,--no-undefined)
set_property(TARGET hairshadow APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/native/src/api/export.map)

if(HS_BUILD_CLI)
  file(GLOB HS_CLI_SOURCES CONFIGURE_DEPENDS native/cli/*.cpp)
  add_executable(hairshadow_cli ${HS_CLI_SOURCES})
  set_target_properties(hairshadow_cli PROPERTIES OUTPUT_NAME hairshadow)
  target_link_libraries(hairshadow_cli PRIVATE hs_render hs_select CLI11::CLI11 hs_warnings)
  hs_layer_view(hairshadow_cli cli SEES core shadow io backend render select)
endif()

# Micro-benchmarks (Google Benchmark): not run by the tests; `hairshadow bench` times whole builds.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(hs_microbench bench/microbench.cpp)
  target_link_libraries(hs_microbench PRIVATE hs_all benchmark::benchmark hs_warnings)
  target_compile_definitions(hs_microbench PRIVATE HS_SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")
else()
  message(STATUS "hairshadow: Google Benchmark not found; hs_microbench is not built")
endif()

if(HS_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB HS_TEST_SOURCES CONFIGURE_DEPENDS tests/native/*.cpp)
  add_executable(hs_tests ${HS_TEST_SOURCES})
  target_link_libraries(hs_tests PRIVATE hs_all hairshadow GTest::gtest GTest::gtest_main hs_warnings ${CMAKE_DL_LIBS})
  target_compile_definitions(hs_tests PRIVATE
    HS_SHARED_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../shared/data"
    HS_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/test_tmp")
  gtest_discover_tests(hs_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

  # The layering: every allowed include compiles in a layer's view, every wrong-way one fails.
  add_test(NAME layers.include_views
    COMMAND ${CMAKE_COMMAND} -DCXX=${CMAKE_CXX_COMPILER} -DVIEWS=${CMAKE_BINARY_DIR}/layers
            -DSHADERS=${CMAKE_CURRENT_SOURCE_DIR}/shaders -DOUT=${CMAKE_BINARY_DIR}/layer_probes -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/layers/check_layers.cmake)

  # The C example doubles as a test that the public header is plain C and the API works from C.
  add_executable(hs_example_minimal examples/minimal.c)
  set_target_properties(hs_example_minimal PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  target_compile_options(hs_example_minimal PRIVATE -Wall -Wextra -pedantic)
  target_link_libraries(hs_example_minimal PRIVATE hairshadow)
  add_test(NAME example.minimal_c COMMAND hs_example_minimal)

  # The ctypes example: NumPy arrays handed over by pointer and stride, no copies in Python.
  # The command line on bad input: clear errors (exit status 2), no crash, no hang.
  if(HS_BUILD_CLI)
    add_test(NAME cli.bad_input COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli/test_cli.sh $<TARGET_FILE:hairshadow_cli>)
    # Outputs on a real full disk (a 512 KiB tmpfs): a clear error, the old file intact. Needs root
    # to mount; elsewhere it exits 77 and ctest reports it skipped (docs/RELIABILITY.md section 5).
    add_test(NAME reliability.full_disk COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/reliability/full_disk.sh $<TARGET_FILE:hairshadow_cli>)
    set_tests_properties(reliability.full_disk PROPERTIES SKIP_RETURN_CODE 77)
  endif()

  # Debian's python3 (with python3-numpy, as Blender's add-on will use), not a PATH-first pyenv.
  set(HS_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with NumPy for the ctypes example test")
  add_test(NAME example.python_ctypes
    COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/examples/python_ctypes.py $<TARGET_FILE:hairshadow>)
  # The eval options of the quality study (scripts/quality_study.py) on synthetic hair.
  if(HS_BUILD_CLI)
    add_test(NAME cli.eval_study
      COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli/test_eval_study.py $<TARGET_FILE:hairshadow_cli>)
    # The study script itself, --quick on a small synthetic groom (about 20 s): every section, and
    # a second run entirely from the cache.
    add_test(NAME cli.quality_study_smoke
      COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli/test_quality_study.py $<TARGET_FILE_DIR:hairshadow_cli>)
    set_tests_properties(cli.quality_study_smoke PROPERTIES TIMEOUT 300)
  endif()

  # README's "Parameters" tables are the library's parameter table, printed by the script.
  add_test(NAME docs.readme_parameters
    COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/parameters_table.py --library $<TARGET_FILE:hairshadow>
            --check ${CMAKE_CURRENT_SOURCE_DIR}/README.md)

  # The add-on: its bpy-free core under plain Python, then the Blender suite in background Blender
  # (serial: it times cancels and measures memory while starting Blender subprocesses).
  # 20 s of the viewport-style soak (scripts/soak.py; the long run is in docs/RELIABILITY.md):
  # RSS growth between the means of two 5 s windows under 16 MiB. The sampling noise of such a
  # difference is ~3 MiB (one sample's sd over the 22-minute run: 4.9 MiB); a visibility map
  # leaked per frame (a 512^2 float map, 1 MiB, for each of 2 lights over ~12 frames) adds ~24 MiB.
  add_test(NAME reliability.soak_short
    COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/soak.py --library $<TARGET_FILE:hairshadow>
            --minutes 0.33 --frames 4 --warmup-seconds 6 --window-seconds 5 --sample-seconds 1
            --csv ${CMAKE_CURRENT_BINARY_DIR}/soak_short.csv --max-growth-mib 16)
  add_test(NAME addon.core
    COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/addon/run_core_tests.py --library $<TARGET_FILE:hairshadow>)
  find_program(HS_BLENDER blender)
  if(HS_BLENDER)
    add_test(NAME addon.blender
      COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/addon/run.py --blender-only --blender ${HS_BLENDER}
              --library $<TARGET_FILE:hairshadow>)
    set_tests_properties(addon.blender PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
    # The viewport preview in Blender's real UI under Xvfb: screenshots of Rendered shading and the
    # overlay, and 50 enter/leave cycles (about a minute on 2 cores; serial: it times frames).
    find_program(HS_XVFB_RUN xvfb-run)
    if(HS_XVFB_RUN)
      add_test(NAME addon.viewport_ui
        COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/addon/ui/run_ui_tests.py --blender ${HS_BLENDER}
                --library $<TARGET_FILE:hairshadow> --out ${CMAKE_CURRENT_BINARY_DIR}/viewport_ui)
      set_tests_properties(addon.viewport_ui PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
      # Loading files (open, revert, home, after an add-on re-enable) from Rendered shading, 8 times:
      # Blender survives each load and the new file's view draws our frame again.
      add_test(NAME addon.viewport_file_load_ui
        COMMAND ${HS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/addon/ui/run_ui_tests.py --blender ${HS_BLENDER}
                --library $<TARGET_FILE:hairshadow> --script ${CMAKE_CURRENT_SOURCE_DIR}/tests/addon/ui/test_file_load_ui.py
                --out ${CMAKE_CURRENT_BINARY_DIR}/viewport_file_load_ui)
      set_tests_properties(addon.viewport_file_load_ui PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
      # The worker-thread crash of issue 11 in Blender's UI, on a virtual display (docs/RELIABILITY.md).
      add_test(NAME addon.blender_ui_worker_thread
        COMMAND ${HS_XVFB_RUN} -a ${HS_BLENDER} --factory-startup --python
                ${CMAKE_CURRENT_SOURCE_DIR}/tests/addon/ui/worker_thread_ui.py -- --library $<TARGET_FILE:hairshadow>)
      set_tests_properties(addon.blender_ui_worker_thread PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE
        PASS_REGULAR_EXPRESSION "UI WORKER OK")
    else()
      message(STATUS "hairshadow: xvfb-run not found; the viewport UI tests are not registered")
    endif()
  else()
    message(STATUS "hairshadow: blender not found; the add-on's Blender tests are not registered")
  endif()
endif()

# The fuzz targets' seed corpora and saved crash reproducers, replayed as tests in every build.
if(HS_BUILD_TESTS AND NOT HS_BUILD_FUZZERS)
  file(GLOB HS_FDP_DIRS /usr/lib/llvm-*/lib/clang/*/include)
  find_path(HS_FUZZED_DATA_PROVIDER_DIR fuzzer/FuzzedDataProvider.h PATHS ${HS_FDP_DIRS} NO_DEFAULT_PATH)
  foreach(target tfx hair obj scene exr capi)
    if(target STREQUAL "capi" AND NOT HS_FUZZED_DATA_PROVIDER_DIR)
      message(STATUS "hairshadow: FuzzedDataProvider.h not found (clang); fuzz.replay.capi is not built")
      continue()
    endif()
    add_executable(fuzz_replay_${target} fuzz/fuzz_${target}.cpp fuzz/replay_main.cpp)
    target_link_libraries(fuzz_replay_${target} PRIVATE hs_all hs_warnings)
    add_test(NAME fuzz.replay.${target}
      COMMAND fuzz_replay_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${target}
              ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/${target})
  endforeach()
  if(HS_FUZZED_DATA_PROVIDER_DIR)
    target_compile_definitions(fuzz_replay_capi PRIVATE HS_FDP_HEADER="${HS_FUZZED_DATA_PROVIDER_DIR}/fuzzer/FuzzedDataProvider.h")
    target_sources(fuzz_replay_capi PRIVATE ${HS_API_SOURCES})
  endif()
endif()

# libFuzzer targets, one per reader plus the C API (fuzz/README.md). Not in the ctest run except
# their seed corpora's regression replay (fuzz.replay.*), which also runs in the plain build.
if(HS_BUILD_FUZZERS)
  foreach(target tfx hair obj scene exr capi)
    add_executable(fuzz_${target} fuzz/fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} PRIVATE hs_all hs_warnings)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
  target_sources(fuzz_capi PRIVATE ${HS_API_SOURCES})
endif()

