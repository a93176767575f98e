#!/usr/bin/env bash
# Installs the Debian 12 packages swba needs, only those missing.
# Usage: tools/install_deps.sh [GROUP]...   (default: host)
#   host     compiler, CMake, Eigen 3.4, OpenCV core, libgpiod, Catch2 v2, libspng; ROS1 bag
#            storage + sensor_msgs (swba_replay --rosbag, a host tool: optional at configure)
#   arm      aarch64 cross toolchain, qemu-user, arm64 OpenCV core + libgpiod + libspng
#   armhf    armhf cross toolchain, armhf OpenCV core + libgpiod + libspng
#   bench    Ceres (benchmarks only; never linked by the product)
#   sanitize clang and its sanitizer runtime
#   fuzz     clang and libFuzzer (libclang_rt.fuzzer is in libclang-rt-14-dev): make fuzz, fuzz-smoke
#   kernel   make test-kernel: qemu-system-x86_64, Debian's kernel + headers + source (gpio-sim
#            is built out of tree), static busybox for the initramfs
#   all      everything above
#   node BUILD_DIR   node-mavlink (npm) into BUILD_DIR/node for the mavlink_node_decode
#            test, never globally; Node.js itself from Debian (nodejs, npm) when missing.
#            Without Node.js or the registry it says so and exits 0: that test then skips.
# As root it installs; otherwise it prints the exact commands and exits 1.
set -euo pipefail

# The decoder the MAVLink output is checked against (tests/mavlink_decode.cjs), pinned.
node_pkgs="node-mavlink@2.3.0 mavlink-mappings@1.0.21-20250824-1"
if [ "${1-}" = node ]; then
  prefix="${2:?usage: install_deps.sh node BUILD_DIR}/node"
  if [ -f "$prefix/node_modules/node-mavlink/package.json" ] &&
     grep -q '"version": "2.3.0"' "$prefix/node_modules/node-mavlink/package.json"; then
    exit 0
  fi
  if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
    if [ "$(id -u)" -eq 0 ]; then
      DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600 -y -q install --no-install-recommends nodejs npm \
        || echo "swba: could not install nodejs/npm: the mavlink_node_decode test will skip" >&2
    else
      echo "swba: Node.js not found (sudo apt-get install nodejs npm): the mavlink_node_decode test will skip" >&2
    fi
  fi
  if command -v npm > /dev/null; then
    mkdir -p "$prefix"
    npm install --prefix "$prefix" --no-audit --no-fund --no-save --loglevel=error $node_pkgs > /dev/null \
      || echo "swba: npm install $node_pkgs failed: the mavlink_node_decode test will skip" >&2
  fi
  exit 0
fi

declare -A pkgs
pkgs[host]="build-essential cmake pkg-config libeigen3-dev libopencv-core-dev libgpiod-dev catch2 libspng-dev librosbag-storage-dev libsensor-msgs-dev"
pkgs[arm]="crossbuild-essential-arm64 qemu-user libopencv-core-dev:arm64 libgpiod-dev:arm64 libspng-dev:arm64"
pkgs[armhf]="crossbuild-essential-armhf qemu-user libopencv-core-dev:armhf libgpiod-dev:armhf libspng-dev:armhf"
pkgs[bench]="libceres-dev"
pkgs[sanitize]="clang libclang-rt-14-dev"
pkgs[fuzz]="clang libclang-rt-14-dev"
pkgs[kernel]="qemu-system-x86 linux-image-amd64 linux-headers-amd64 linux-source-6.1 busybox-static kmod cpio xz-utils bc"

groups=("$@")
[ ${#groups[@]} -eq 0 ] && groups=(host)
want=()
for g in "${groups[@]}"; do
  case "$g" in
    all) want+=(${pkgs[host]} ${pkgs[arm]} ${pkgs[armhf]} ${pkgs[bench]} ${pkgs[sanitize]} ${pkgs[fuzz]} ${pkgs[kernel]}) ;;
    host|arm|armhf|bench|sanitize|fuzz|kernel) want+=(${pkgs[host]} ${pkgs[$g]}) ;;
    *) echo "install_deps.sh: unknown group '$g' (host|arm|armhf|bench|sanitize|fuzz|kernel|all)" >&2; exit 2 ;;
  esac
done

missing=()
archs=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" && continue
  [[ " ${missing[*]-} " == *" $p "* ]] && continue
  missing+=("$p")
  case "$p" in *:arm64) archs+=(arm64) ;; *:armhf) archs+=(armhf) ;; esac
done
[ ${#missing[@]} -eq 0 ] && exit 0

new_archs=()
for a in $(printf '%s\n' "${archs[@]-}" | sort -u); do
  dpkg --print-foreign-architectures | grep -qx "$a" || new_archs+=("$a")
done

if [ "$(id -u)" -ne 0 ]; then
  echo "swba: missing Debian packages: ${missing[*]}" >&2
  echo "swba: run this as root, or install them first:" >&2
  for a in "${new_archs[@]-}"; do [ -n "$a" ] && echo "  sudo dpkg --add-architecture $a" >&2; done
  echo "  sudo apt-get update && sudo apt-get install -y --no-remove ${missing[*]}" >&2
  exit 1
fi

export DEBIAN_FRONTEND=noninteractive
apt_opts=(-o DPkg::Lock::Timeout=600 -y -q)
for a in "${new_archs[@]-}"; do [ -n "$a" ] && dpkg --add-architecture "$a"; done
echo "swba: installing ${missing[*]}"
apt-get "${apt_opts[@]}" update > /dev/null
# --no-remove: co-installing foreign-architecture -dev packages must never remove amd64 ones.
apt-get "${apt_opts[@]}" install --no-install-recommends --no-remove "${missing[@]}"
