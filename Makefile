# Thin wrapper over CMake. `make demo` and `make test` each install what is missing and build.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
SINTEL ?= ../shared/data/sintel
CMAKE_FLAGS ?= -DCMAKE_BUILD_TYPE=Release

.PHONY: all deps configure build test demo bench clean format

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

# The main job, until the Blender engine takes it over: evaluate every method on the Sintel groom
# against the exact reference, benchmark their cost against a plain depth map, then render the
# Sintel example (hair and head, key and rim light) to EXR and PNG.
demo: build
	@test -f $(SINTEL)/sintel_hair.tfx || { echo "demo: Sintel data not found in $(SINTEL) (set SINTEL=...)"; exit 1; }
	$(BUILD_DIR)/hairshadow eval --hair $(SINTEL)/sintel_hair.tfx --up y --methods all
	$(BUILD_DIR)/hairshadow bench --hair $(SINTEL)/sintel_hair.tfx --up y --methods all --repeats 3
	@mkdir -p out
	$(BUILD_DIR)/hairshadow render examples/sintel.json -o out/sintel.exr --png out/sintel.png \
	  --visibility-png out/sintel_visibility.png

bench: build
	$(BUILD_DIR)/hairshadow bench --hair $(SINTEL)/sintel_hair.tfx --up y --methods all --repeats 9

format:
	clang-format -i $$(git ls-files '*.h' '*.cpp')

clean:
	rm -rf $(BUILD_DIR)
