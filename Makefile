# Thin wrapper over CMake presets; see README.md.
#   make demo   install deps, build Release, run the demo
#   make test   install deps, build, run ctest and the other checks
#   make bench  the benchmarks, the peers side by side (bench/peers.sh) and the
#               end-to-end workloads, quality and live (bench/end_to_end.sh)
# CI (CI=true) builds with warnings as errors.
PRESET ?= $(if $(filter true,$(CI)),ci,release)
BUILD_DIR := build
JOBS ?= $(shell nproc)
# ccache keys on absolute paths unless told the tree's root: with it, a fresh
# clone elsewhere (CI) reuses the objects compiled here.
export CCACHE_BASEDIR ?= $(CURDIR)
# ...and not the build folder either: the sanitizer builds compile with -g,
# for which ccache hashes the working directory by default, so that a clone
# elsewhere missed every object they had compiled here.
export CCACHE_NOHASHDIR ?= 1

.PHONY: all deps configure build test demo bench format format-check clean asan tsan fuzz

all: build

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build --preset $(PRESET) -j $(JOBS)

test: build format-check
	@ctest --preset $(PRESET) -j $(JOBS)

demo: build
	@$(BUILD_DIR)/bin/studio4d demo --out out/demo

# The peers (Open3D, VTK) are installed for the benchmarks only.
bench: build
	@bash scripts/install-bench-deps.sh
	@bash bench/run.sh $(BUILD_DIR)
	@bash bench/peers.sh $(BUILD_DIR)
	@bash bench/end_to_end.sh $(BUILD_DIR)

format:
	@git ls-files -z -- '*.h' '*.cc' | xargs -0 clang-format -i

format-check:
	@git ls-files -z -- '*.h' '*.cc' | xargs -0 clang-format --dry-run -Werror
	@echo "format-check: ok"

# Sanitizer and fuzz builds (docs/robustness.md), each in its own folder;
# .ci/run runs all three after `make test`. Low priority: they are long.
# ASAN_MODULES: a prefix of the module graph (src/studio4d/CMakeLists.txt)
# to build and test, e.g. "core;mesh;capture"; empty: the whole suite.
# ASAN_CTEST_ARGS: more ctest arguments (.ci/run leaves the scale tests out
# with -E).
ASAN_MODULES ?=
asan: deps
	@cmake --preset asan -DSTUDIO4D_ONLY_MODULES="$(ASAN_MODULES)" >/dev/null
	@nice -n 15 cmake --build --preset asan -j $(JOBS)
	@ctest --preset asan -j $(JOBS) $(ASAN_CTEST_ARGS)

# The tests whose threads are std::threads (the recorder's receive and write
# threads, the view server's and live feed's, the live camera source's).
# Not the TBB-parallel tests: Debian's libtbb is not built with TSan, so the
# hand-over of every task is invisible to it and each parallel_for reports
# races that are not there (docs/robustness.md, "ThreadSanitizer").
# TSAN_MODULES: as ASAN_MODULES.
TSAN_MODULES ?=
TSAN_TARGETS ?= acquire_recorder_test view_live_feed_test view_server_test \
  pipeline_live_cameras_test
TSAN_TESTS := ^(acquire/recorder_test|view/live_feed_test|view/server_test|pipeline/live_cameras_test)$$
tsan: deps
	@cmake --preset tsan -DSTUDIO4D_ONLY_MODULES="$(TSAN_MODULES)" >/dev/null
	@nice -n 15 cmake --build --preset tsan -j $(JOBS) --target $(TSAN_TARGETS)
	@ctest --preset tsan -R '$(TSAN_TESTS)'

FUZZ_SECONDS ?= 30
fuzz: deps
	@cmake --preset fuzz >/dev/null
	@nice -n 15 cmake --build --preset fuzz -j $(JOBS)
	@bash scripts/fuzz.sh build-fuzz $(FUZZ_SECONDS)

clean:
	@rm -rf $(BUILD_DIR) build-asan build-tsan build-fuzz
