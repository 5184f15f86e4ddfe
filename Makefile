# Thin wrapper over CMake. `make demo` and `make test` each install what is missing and build.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
SINTEL ?= ../shared/data/sintel
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release

ADDON_PYTHON ?= /usr/bin/python3
ADDON_LIB = $(BUILD_DIR)/libhairshadow.so

.PHONY: all deps configure build test demo demo-methods bench clean format addon install-addon addon-test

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
