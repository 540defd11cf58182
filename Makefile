# The user's entry points. Every target installs missing Debian packages first
# (scripts/install-deps.sh is idempotent and quick when all are present).
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= demo-output
# make fuzz: seconds per harness.
FUZZ_SECONDS ?= 20
# make asan: ctest labels left out; `heavy` marks tests that take minutes under ASan (rendering:
# SimRender.*, SimRecording.*, ScanMode.*, SimCourse.*, one SimWorld test; the quick simulated
# SLAM check), set with
# minemap_test(... HEAVY ...) in cmake/MinemapTargets.cmake; `slow`: left out of make test.
ASAN_EXCLUDE ?= slow|heavy
# make tsan: the tests that run threads (threaded SLAM teardown and its mapping stage, parallel
# occupancy integration, the depth stream's error path, concurrent atomic writers). Rendering and
# DepthStream.FramesInFlight... (SGM at -O0) take over 5 minutes under TSan: left out.
TSAN_TARGETS = slam_tests slam_threaded_tests occupancy_tests depth_tests io_tests
TSAN_TESTS = MappingStage|ThreadedTeardown|DepthStream.SourceErrors|Integration\.DeterministicWithAnyNumberOfThreads|WritersOnManyThreads

.PHONY: all deps configure build test test-all demo bench asan tsan fuzz format clean

all: build

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake --preset release >/dev/null

build: configure
	@cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) -LE slow

test-all: build
	@cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

demo: build
	@$(BUILD_DIR)/bin/minemap demo --out $(DEMO_OUT)

bench: build
	@scripts/run-benchmarks.sh $(BUILD_DIR)

asan: deps
	@cmake --preset debug-asan >/dev/null
	@cmake --build build-asan -j $(JOBS)
	@cd build-asan && ctest --output-on-failure -j $(JOBS) -LE '$(ASAN_EXCLUDE)'

tsan: deps
	@cmake --preset debug-tsan >/dev/null
	@cmake --build build-tsan -j $(JOBS) --target $(TSAN_TARGETS)
	@cd build-tsan && \
		TSAN_OPTIONS="halt_on_error=1 suppressions=$(CURDIR)/scripts/tsan-suppressions.txt" \
		ctest --output-on-failure -j $(JOBS) -R '$(TSAN_TESTS)'

fuzz: deps
	@CC=clang-14 CXX=clang++-14 cmake --preset fuzz >/dev/null
	@cmake --build build-fuzz -j $(JOBS) --target minemap_fuzzers
	@FUZZ_SECONDS=$(FUZZ_SECONDS) scripts/run-fuzzers.sh build-fuzz

format:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

clean:
	@rm -rf $(BUILD_DIR) build-asan build-tsan build-fuzz
