# swba's front door: a thin wrapper over CMake. See README.md.
#   make run        build and run the main job (installs missing Debian packages as root)
#   make test       build and run the unit tests on the host (installs missing packages as root)
#   make bench      build and run the benchmarks (Ceres comparison when libceres-dev is present)
#   make test-arm   cross-build for aarch64 and run the same tests under qemu-aarch64
#   make build-armhf cross-build the product for 32-bit ARM (Cortex-A7, NEON)
#   make sanitize   ASan + UBSan build of the tests, run
#   make soak       the soak test: SOAK_FRAMES (default 100000) frames under injected faults (docs/soak.md)
#   make clean
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
BUILD ?= build
CMAKE_FLAGS ?=
CTEST_FLAGS ?= --output-on-failure

.PHONY: all deps run test bench test-arm build-armhf sanitize soak clean configure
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
	cd $(BUILD) && ctest $(CTEST_FLAGS) -j $(JOBS)

bench: configure
	@tools/install_deps.sh bench || echo "swba: Ceres not installed: benchmarks run without the Ceres comparison"
	cmake -S . -B $(BUILD) > /dev/null
	cmake --build $(BUILD) -j $(JOBS)
	tools/run_benchmarks.sh $(BUILD)

test-arm:
	@tools/install_deps.sh arm
	@cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake \
	  > build-arm64.configure.log 2>&1 || (cat build-arm64.configure.log; exit 1)
	cmake --build build-arm64 -j $(JOBS)
	cd build-arm64 && ctest $(CTEST_FLAGS) -j $(JOBS)

build-armhf:
	@tools/install_deps.sh armhf
	@cmake -S . -B build-armhf -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-arm-linux-gnueabihf.cmake \
	  -DSWBA_BUILD_TOOLS=OFF -DSWBA_BUILD_TESTS=OFF > build-armhf.configure.log 2>&1 || (cat build-armhf.configure.log; exit 1)
	cmake --build build-armhf -j $(JOBS)

sanitize:
	@tools/install_deps.sh sanitize
	@cmake -S . -B build-sanitize -DSWBA_SANITIZE=address,undefined -DCMAKE_BUILD_TYPE=Debug \
	  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DCMAKE_C_FLAGS_DEBUG="-O1 -g" \
	  -DSWBA_BUILD_TOOLS=OFF > build-sanitize.configure.log 2>&1 || (cat build-sanitize.configure.log; exit 1)
	cmake --build build-sanitize -j $(JOBS)
	cd build-sanitize && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
	  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ctest $(CTEST_FLAGS) -j $(JOBS)

soak: configure
	cmake --build $(BUILD) -j $(JOBS) --target swba_soak
	$(BUILD)/bin/swba_soak --frames $(SOAK_FRAMES) --out $(BUILD)/soak_out

clean:
	rm -rf build build-arm64 build-armhf build-sanitize build-kernel build*.configure.log out

# The HAL contract suite on the kernel's vivid + gpio-sim in a qemu VM (see tests/kernel/run.sh).
.PHONY: test-kernel
test-kernel:
	tests/kernel/run.sh
