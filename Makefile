# swba's front door: a thin wrapper over CMake. See README.md.
#   make run        build and run the main job (installs missing Debian packages as root)
#   make test       build and run the unit tests on the host (installs missing packages as root;
#                   node-mavlink from npm into $(BUILD)/node for the MAVLink decoding test)
#   make bench      build and run the benchmarks (Ceres comparison when libceres-dev is present)
#   make timing-overlays  regenerate config/targets/cortex-a72.yaml and cortex-a53.yaml with
#                   swba_timing --fit (one full run, ~5 min; docs/timing_budget.md)
#   make test-arm   cross-build for aarch64 and run the same tests under qemu-aarch64
#   make build-armhf cross-build the product for 32-bit ARM (Cortex-A7, NEON)
#   make sanitize   ASan + UBSan build of the tests, run
#   make tsan       ThreadSanitizer build of the threaded parts' tests (the SPSC ring with a
#                   producer thread, sync, sim rig, HAL contracts, the trigger thread on an
#                   injected line), run; the libgpiod trigger thread on a real line runs under
#                   TSan inside make test-kernel (needs gpio-sim)
#   make fuzz       libFuzzer targets (clang, build-fuzz/), FUZZ_SECONDS per target (default 600)
#   make fuzz-smoke the same, FUZZ_SMOKE_SECONDS (default 10) per target from the committed corpus (CI)
#   make soak       the soak test: SOAK_FRAMES (default 100000) frames under injected faults (docs/soak.md)
#   make clean
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
BUILD ?= build
CMAKE_FLAGS ?=
CTEST_FLAGS ?= --output-on-failure

.PHONY: all deps run test bench timing-overlays test-arm build-armhf sanitize tsan soak clean configure
SOAK_FRAMES ?= 100000

all: configure
	cmake --build $(BUILD) -j $(JOBS)

deps:
	@tools/install_deps.sh host

configure: deps
	@cmake -S . -B $(BUILD) $(CMAKE_FLAGS) > $(BUILD).configure.log 2>&1 || (cat $(BUILD).configure.log; exit 1)

run: all
	tools/run_main_job.sh $(BUILD)

test: all
	@tools/install_deps.sh node $(BUILD)
	cd $(BUILD) && ctest $(CTEST_FLAGS) -j $(JOBS)

bench: configure
	@tools/install_deps.sh bench || echo "swba: Ceres not installed: benchmarks run without the Ceres comparison"
	cmake -S . -B $(BUILD) > /dev/null
	cmake --build $(BUILD) -j $(JOBS)
	tools/run_benchmarks.sh $(BUILD)

timing-overlays: configure
	cmake --build $(BUILD) -j $(JOBS) --target swba_timing
	$(BUILD)/bin/swba_timing --target config/targets/cortex-a72-1.5ghz.txt \
	  --also-target config/targets/cortex-a53-1.2ghz.txt --fit

test-arm:
	@tools/install_deps.sh arm
	@cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake -DSWBA_DEBUG_INFO=-g0 \
	  > build-arm64.configure.log 2>&1 || (cat build-arm64.configure.log; exit 1)
	cmake --build build-arm64 -j $(JOBS)
	cd build-arm64 && ctest $(CTEST_FLAGS) -j $(JOBS)

build-armhf:
	@tools/install_deps.sh armhf
	@cmake -S . -B build-armhf -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-arm-linux-gnueabihf.cmake -DSWBA_DEBUG_INFO=-g0 \
	  -DSWBA_BUILD_TOOLS=OFF -DSWBA_BUILD_TESTS=OFF > build-armhf.configure.log 2>&1 || (cat build-armhf.configure.log; exit 1)
	cmake --build build-armhf -j $(JOBS)

# ASan + UBSan (gcc). Under the sanitizers the long tests run shortened
# (tests/support/test_length.hpp): the same code paths, the accuracy bounds of the long runs
# asserted on the host run.
sanitize:
	@tools/install_deps.sh sanitize
	@cmake -S . -B build-sanitize -DSWBA_SANITIZE=address,undefined -DCMAKE_BUILD_TYPE=Debug \
	  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DCMAKE_C_FLAGS_DEBUG="-O1 -g1" \
	  -DSWBA_BUILD_TOOLS=OFF > build-sanitize.configure.log 2>&1 || (cat build-sanitize.configure.log; exit 1)
	cmake --build build-sanitize -j $(JOBS)
	cd build-sanitize && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest $(CTEST_FLAGS) -j $(JOBS)

TSAN_TESTS = test_common test_sync test_sim test_hal_contract test_gpio test_recorder test_correction_queue
TSAN_BUILD = build-tsan
.PHONY: tsan-configure
tsan-configure:
	@tools/install_deps.sh host
	@cmake -S . -B $(TSAN_BUILD) -DSWBA_SANITIZE=thread -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DSWBA_BUILD_TOOLS=OFF > $(TSAN_BUILD).configure.log 2>&1 || (cat $(TSAN_BUILD).configure.log; exit 1)

tsan: tsan-configure
	cmake --build $(TSAN_BUILD) -j $(JOBS) --target $(TSAN_TESTS)
	cd $(TSAN_BUILD) && TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 \
	  ctest $(CTEST_FLAGS) -j $(JOBS) -R '^($(subst $(space),|,$(TSAN_TESTS))):'

space := $(empty) $(empty)

soak: configure
	cmake --build $(BUILD) -j $(JOBS) --target swba_soak
	$(BUILD)/bin/swba_soak --frames $(SOAK_FRAMES) --out $(BUILD)/soak_out

clean:
	rm -rf build build-arm64 build-armhf build-sanitize build-tsan build-kernel build-fuzz build*.configure.log out

# libFuzzer targets of tests/fuzz/ (docs/fuzzing.md): clang, ASan + UBSan, a build tree of their own.
# New corpus entries go to build-fuzz/fuzz-corpus/, crash inputs to build-fuzz/fuzz-artifacts/.
FUZZ_SECONDS ?= 600
FUZZ_SMOKE_SECONDS ?= 10
FUZZ_BUILD ?= build-fuzz
.PHONY: fuzz fuzz-smoke fuzz-build
fuzz-build:
	@tools/install_deps.sh fuzz
	@CC=clang CXX=clang++ cmake -S . -B $(FUZZ_BUILD) -DSWBA_FUZZ=ON -DSWBA_LINKER= \
	  -DSWBA_BUILD_TESTS=OFF -DSWBA_BUILD_TOOLS=OFF -DCMAKE_BUILD_TYPE=Debug \
	  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" -DCMAKE_C_FLAGS_DEBUG="-O1 -g1" \
	  > $(FUZZ_BUILD).configure.log 2>&1 || (cat $(FUZZ_BUILD).configure.log; exit 1)
	cmake --build $(FUZZ_BUILD) -j $(JOBS) --target fuzz_all

fuzz: fuzz-build
	tools/run_fuzz.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

fuzz-smoke: fuzz-build
	FUZZ_FRESH=1 FUZZ_JOBS=$(JOBS) tools/run_fuzz.sh $(FUZZ_BUILD) $(FUZZ_SMOKE_SECONDS)

# The HAL contract and V4L2 tests on the kernel's vivid + gpio-sim in a qemu VM (see
# tests/kernel/run.sh): the very binaries of the host tree and of the TSan tree, so the stage
# compiles nothing when `make test` and `make tsan` ran before it. GPIOD2_BUILD=DIR: also run the
# trigger and GPIO cases of DIR's test_hal_contract, a tree built against libgpiod 2.x.
GPIOD2_BUILD ?=
.PHONY: test-kernel
test-kernel: configure tsan-configure
	cmake --build $(BUILD) -j $(JOBS) --target test_hal_contract test_v4l2 swba_fw swba_probe
	cmake --build $(TSAN_BUILD) -j $(JOBS) --target test_hal_contract
	tests/kernel/run.sh $(BUILD) $(TSAN_BUILD) $(GPIOD2_BUILD)

# The real-data stress suite (docs/evaluation.md): every clip of ../shared/data (or
# $SWBA_DATA_DIR) through swba_replay for each playback variant (stride 1/2/3, reverse,
# palindrome, start 5/10/20, gain 0.5/1.5) in both window modes, STRESS_JOBS runs at a time.
# One table on stdout; out/stress.json, out/stress.svg, each run's files under out/stress/.
STRESS_JOBS ?= 2
STRESS_DATA ?= $(or $(SWBA_DATA_DIR),../shared/data)
.PHONY: stress
stress: configure
	cmake --build $(BUILD) -j $(JOBS) --target swba_replay swba_stress
	@echo "stress: commit $$(git rev-parse --short HEAD 2>/dev/null || echo unknown)$$(git diff --quiet HEAD 2>/dev/null || echo ' (with local changes)'), $$(date -u +%Y-%m-%d), host $$(uname -n), $$(nproc) cores"
	$(BUILD)/bin/swba_stress --replay $(BUILD)/bin/swba_replay --data $(STRESS_DATA) --out out --jobs $(STRESS_JOBS)

# The same suite under the name the evaluation docs and users reach for first.
.PHONY: eval
eval: stress
