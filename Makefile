# Thin wrapper over CMake. `make demo` and `make test` each install what is missing and build.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
SINTEL ?= ../shared/data/sintel
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release

ADDON_PYTHON ?= /usr/bin/python3
ADDON_LIB = $(BUILD_DIR)/libhairshadow.so

.PHONY: all deps configure build test demo demo-methods bench quality clean format addon install-addon addon-test sanitize tsan fuzz fuzz-build

all: build

deps:
	@scripts/install-deps.sh

$(BUILD_DIR)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD_DIR) $(CMAKE_FLAGS)

configure: $(BUILD_DIR)/CMakeCache.txt

build: deps configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

# The main job: build everything, package the add-on and install it into a throwaway Blender user
# config, build the example scene (a head with Blender's own hair particles: children, clumping,
# curl; a key and a rim light), batch-render it with `-E HAIR_SHADOW`, and write EXR and PNG to
# out/demo. Then render the Sintel example through the command line (frame time printed).
demo: build
	$(ADDON_PYTHON) scripts/addon/demo.py --library $(ADDON_LIB) --out out/demo
	@if test -f $(SINTEL)/sintel_hair.tfx; then \
	  $(BUILD_DIR)/hairshadow render examples/sintel.json -o out/sintel.exr --png out/sintel.png \
	    --visibility-png out/sintel_visibility.png; \
	else echo "demo: Sintel data not found in $(SINTEL); skipping the Sintel render"; fi

# Every shadow method on the Sintel groom: error against the exact reference, then cost against a
# plain depth map.
demo-methods: build
	@test -f $(SINTEL)/sintel_hair.tfx || { echo "demo-methods: Sintel data not found in $(SINTEL)"; exit 1; }
	$(BUILD_DIR)/hairshadow eval --hair $(SINTEL)/sintel_hair.tfx --up y --methods all
	$(BUILD_DIR)/hairshadow bench --hair $(SINTEL)/sintel_hair.tfx --up y --methods all --repeats 3

# The quality study (docs/QUALITY.md and its figures; issue 13): every method on Sintel, the Cycles
# comparison, temporal stability. Results are cached in out/quality/cache, so a rerun computes only
# what is new (QUALITY_FLAGS=--fresh recomputes everything; --quick is a smoke run).
QUALITY_FLAGS ?=
quality: build
	@test -f $(SINTEL)/sintel_hair.tfx || { echo "quality: Sintel data not found in $(SINTEL)"; exit 1; }
	$(ADDON_PYTHON) scripts/quality_study.py --build $(BUILD_DIR) --sintel $(SINTEL) $(QUALITY_FLAGS)

# The add-on as an installable zip (legacy bl_info) and a Blender 4.2+ extension, library inside.
# Debian's python3 (not a PATH-first pyenv) so Blender and the scripts agree on NumPy.
addon: build
	$(ADDON_PYTHON) scripts/addon/package.py --library $(ADDON_LIB) --output out/addon

# Into the user's own Blender (~/.config/blender/VERSION), enabled.
BLENDER ?= blender
install-addon: addon
	@v=$$($(BLENDER) -b --factory-startup --version 2>/dev/null | awk '/^Blender/{split($$2, a, "."); print a[1] "." a[2]; exit}'); \
	test -n "$$v" || { echo "install-addon: cannot run $(BLENDER)"; exit 1; }; \
	$(ADDON_PYTHON) scripts/addon/install.py --zip $$(ls out/addon/hair_shadow-*-addon.zip | head -1) --enable \
	  --blender $(BLENDER) --user-scripts $$HOME/.config/blender/$$v/scripts --user-config $$HOME/.config/blender/$$v/config

addon-test: build
	$(ADDON_PYTHON) tests/addon/run.py --library $(ADDON_LIB)

bench: build
	$(BUILD_DIR)/hairshadow bench --hair $(SINTEL)/sintel_hair.tfx --up y --methods all --repeats 9

format:
	clang-format -i $$(git ls-files '*.h' '*.cpp')

clean:
	rm -rf $(BUILD_DIR)

# ---- reliability (docs/RELIABILITY.md) ------------------------------------------------------------
FUZZ_TARGETS ?= tfx hair obj scene exr capi
# Each sanitizer tree is its own build folder, configured once and then built incrementally.
SAN_FLAGS = -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=gcc -DCMAKE_CXX_COMPILER=g++
SAN_ENV = ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers/lsan.supp
# The native suite without the Sintel data tests (minutes under ASan; the same code runs in the
# synthetic tests) and the CLI bad-input script, under AddressSanitizer + UBSan with leak checks,
# then every fuzz target's seed corpus and saved reproducers.
SANITIZE_GTEST_FILTER ?= -Sintel.*
sanitize: deps
	@test -f build-asan/CMakeCache.txt || cmake -S . -B build-asan $(SAN_FLAGS) -DHS_SANITIZE=address,undefined
	cmake --build build-asan -j $(JOBS) --target hs_tests hairshadow_cli $(addprefix fuzz_replay_,$(FUZZ_TARGETS))
	$(SAN_ENV) build-asan/hs_tests --gtest_filter='$(SANITIZE_GTEST_FILTER)' --gtest_brief=1
	$(SAN_ENV) bash tests/cli/test_cli.sh build-asan/hairshadow
	@for t in $(FUZZ_TARGETS); do echo "replay $$t under ASan"; \
	  $(SAN_ENV) build-asan/fuzz_replay_$$t fuzz/corpus/$$t fuzz/regressions/$$t > /dev/null || exit 1; done
	@echo "sanitize: ASan + UBSan + LSan clean"

# The threaded tests under ThreadSanitizer (CPU backend, TBB serial: neither lavapipe nor Debian's
# libtbb is instrumented; tests/sanitizers/tsan.supp says why nothing is suppressed).
TSAN_GTEST_FILTER ?= Threading.*
tsan: deps
	@test -f build-tsan/CMakeCache.txt || cmake -S . -B build-tsan $(SAN_FLAGS) -DHS_SANITIZE=thread -DHS_ENABLE_VULKAN=OFF -DHS_BUILD_CLI=OFF
	cmake --build build-tsan -j $(JOBS) --target hs_tests
	TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$(CURDIR)/tests/sanitizers/tsan.supp" \
	  build-tsan/hs_tests --gtest_filter='$(TSAN_GTEST_FILTER)'
	@echo "tsan: ThreadSanitizer clean"

# libFuzzer (clang): every target for FUZZ_SECONDS from its seed corpus (fuzz/corpus/<target>),
# growing a working corpus in $(FUZZ_OUT)/<target> (out/fuzz); a crash is saved as $(FUZZ_OUT)/crash-<target>-*
# and fails the target (copy it to fuzz/regressions/<target>/ so it replays as a test).
FUZZ_SECONDS ?= 60
FUZZ_OUT ?= out/fuzz
fuzz-build: deps
	@test -f build-fuzz/CMakeCache.txt || cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DHS_SANITIZE=address,undefined -DHS_BUILD_FUZZERS=ON \
	  -DHS_BUILD_TESTS=OFF -DHS_BUILD_CLI=OFF -DHS_ENABLE_VULKAN=OFF
	cmake --build build-fuzz -j $(JOBS) --target $(addprefix fuzz_,$(FUZZ_TARGETS))
fuzz: fuzz-build
	@mkdir -p $(FUZZ_OUT)
	@for t in $(FUZZ_TARGETS); do mkdir -p $(FUZZ_OUT)/$$t; \
	  echo "fuzz_$$t for $(FUZZ_SECONDS) s"; \
	  $(SAN_ENV) build-fuzz/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -timeout=30 -rss_limit_mb=2560 -max_len=65536 \
	    -print_final_stats=1 -artifact_prefix=$(FUZZ_OUT)/crash-$$t- $(FUZZ_OUT)/$$t fuzz/corpus/$$t > $(FUZZ_OUT)/$$t.log 2>&1 \
	    || { tail -40 $(FUZZ_OUT)/$$t.log; echo "fuzz_$$t: FINDING (reproducer in $(FUZZ_OUT)/crash-$$t-*)"; exit 1; }; \
	  grep -E '^#[0-9]+[[:space:]]+DONE' $(FUZZ_OUT)/$$t.log | tail -1; done

