# Thin wrapper over CMake presets; see README.md.
#   make demo   install deps, build Release, run the demo
#   make test   install deps, build, run ctest and the other checks
# CI (CI=true) builds with warnings as errors.
PRESET ?= $(if $(filter true,$(CI)),ci,release)
BUILD_DIR := build
JOBS ?= $(shell nproc)
# ccache keys on absolute paths unless told the tree's root: with it, a fresh
# clone elsewhere (CI) reuses the objects compiled here.
export CCACHE_BASEDIR ?= $(CURDIR)

.PHONY: all deps configure build test demo bench format format-check clean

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

bench: build
	@bash bench/run.sh $(BUILD_DIR)

format:
	@git ls-files -z -- '*.h' '*.cc' | xargs -0 clang-format -i

format-check:
	@git ls-files -z -- '*.h' '*.cc' | xargs -0 clang-format --dry-run -Werror
	@echo "format-check: ok"

clean:
	@rm -rf $(BUILD_DIR)
