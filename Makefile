# The user's entry points. Every target installs missing Debian packages first
# (scripts/install-deps.sh is idempotent and quick when all are present).
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_OUT ?= demo-output
# make fuzz: seconds per harness.
FUZZ_SECONDS ?= 20
# make asan: the whole suite (every test make test runs) under AddressSanitizer + UBSan at -O1.
# `heavy` marks the tests that take minutes there (rendering, SLAM end to end, the run); they
# stay in: make asan ASAN_EXCLUDE='slow|heavy' leaves them out for a quick pass.
ASAN_EXCLUDE ?= slow
# make tsan (-O1): the tests that run threads: the threaded SLAM (mapping stage, teardown mid-run),
# parallel occupancy integration, the depth stream (its error path and frames in flight) and
# concurrent atomic writers. history_size=7 lets TSan restore the stacks of earlier accesses, which
# -O1 inlining otherwise loses, so that the suppressions for the uninstrumented TBB and OpenCV match
# (scripts/tsan-suppressions.txt says why each is safe). The tests run one at a time on one CPU
# (TSAN_CPU, the first this process may use): TBB then starts no worker threads, so the reports
# inside TBB, which the suppressions drop anyway at a high cost, do not arise, while our own
# threads still interleave and are checked (a whole threaded run took 220 s so, against more than
# 50 minutes on two CPUs). make tsan TSAN_ALL=1 adds the builds and tests too long for CI: a
# checkpoint taken while mapping runs, the run's frame loader, whole threaded runs and the live
# run (pipeline_run_tests: the whole pipeline built under TSan); docs/hardening.md.
TSAN_TARGETS = slam_tests slam_threaded_tests occupancy_tests depth_tests io_tests
TSAN_TESTS = MappingStage|ThreadedTeardown|^DepthStream\.|Integration\.DeterministicWithAnyNumberOfThreads|WritersOnManyThreads
ifdef TSAN_ALL
TSAN_TARGETS += slam_map_file_tests pipeline_run_tests
TSAN_TESTS := $(TSAN_TESTS)|^SlamMapFileRun\.ThreadedCheckpoint|^FrameSource\.|^Run\.|^LiveRun\.
endif
TSAN_CPU ?= $(shell grep -m1 Cpus_allowed_list /proc/self/status | sed 's/.*:[[:space:]]*//; s/[-,].*//')
# make soak: the long simulated roadway through SLAM and the occupancy map (bench/soak_roadway.cpp).
SOAK_LENGTH_M ?= 2000

# make ros: ROS 1 from Debian (scripts/install-deps.sh --ros), then --bag, the minemap_ros node
# and the tests labelled ros (docs/ros.md).
ROS_TARGETS = minemap minemap_ros ros1_bag_tests ros1_node_tests

.PHONY: all deps configure build test test-all demo bench soak asan tsan fuzz format clean ros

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

soak: build
	@mkdir -p $(BUILD_DIR)/bench-results
	@$(BUILD_DIR)/bin/soak_roadway --length $(SOAK_LENGTH_M) --json $(BUILD_DIR)/bench-results/soak.json

ros:
	@scripts/install-deps.sh --ros
	@cmake --preset release >/dev/null
	@cmake --build $(BUILD_DIR) -j $(JOBS) --target $(ROS_TARGETS)
	@cd $(BUILD_DIR) && ctest --output-on-failure -j 1 -L ros

asan: deps
	@cmake --preset asan >/dev/null
	@cmake --build build-asan -j $(JOBS)
	@cd build-asan && ctest --output-on-failure -j $(JOBS) -LE '$(ASAN_EXCLUDE)'

tsan: deps
	@cmake --preset tsan >/dev/null
	@cmake --build build-tsan -j $(JOBS) --target $(TSAN_TARGETS)
	@cd build-tsan && \
		TSAN_OPTIONS="halt_on_error=1 history_size=7 suppressions=$(CURDIR)/scripts/tsan-suppressions.txt" \
		taskset -c $(TSAN_CPU) ctest --output-on-failure -j 1 -R '$(TSAN_TESTS)'

fuzz: deps
	@CC=clang-14 CXX=clang++-14 cmake --preset fuzz >/dev/null
	@cmake --build build-fuzz -j $(JOBS) --target minemap_fuzzers
	@FUZZ_SECONDS=$(FUZZ_SECONDS) scripts/run-fuzzers.sh build-fuzz

format:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

clean:
	@rm -rf $(BUILD_DIR) build-asan build-tsan build-fuzz
