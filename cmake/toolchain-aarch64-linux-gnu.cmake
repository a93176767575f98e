# Cross-build for 64-bit ARM boards (Cortex-A53/A72 class: Raspberry Pi 3/4, i.MX8, RK3399).
# Debian multiarch: arm64 -dev packages live in /usr/lib/aarch64-linux-gnu beside amd64.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# -mcpu=cortex-a53 runs on A72 too; override SWBA_ARM_CPU for a tuned build.
set(SWBA_ARM_CPU "cortex-a53" CACHE STRING "ARM -mcpu")
set(CMAKE_C_FLAGS_INIT "-mcpu=${SWBA_ARM_CPU}")
set(CMAKE_CXX_FLAGS_INIT "-mcpu=${SWBA_ARM_CPU}")

# Search arm64 libraries only; programs (cmake, pkg-config) from the host.
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
set(CMAKE_IGNORE_PATH /usr/lib/x86_64-linux-gnu /lib/x86_64-linux-gnu)

# bookworm has no aarch64-linux-gnu-pkg-config: point the host one at the arm64 .pc files.
set(ENV{PKG_CONFIG_LIBDIR} "/usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "")

# Tests run under user-mode emulation (binfmt is not active on the CI machines).
# The loader prefix is the multiarch root ("-L /"), where the arm64 libc, libstdc++ and
# the arm64 -dev packages' libraries are installed together. With the cross sysroot
# ("-L /usr/aarch64-linux-gnu") qemu 7.2 hangs in the first pthread_create of a
# dynamically linked program on these machines (a static one runs): measured, not guessed.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L /)
