#!/usr/bin/env bash
# make test-kernel: the HAL contract suite against the kernel's own vivid and gpio-sim
# drivers, in Debian's kernel booted by qemu-system-x86_64 (TCG: /dev/kvm on these machines
# does not boot a stock kernel). Exit 0 only when the suite passed inside the VM.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
tools/install_deps.sh host kernel
kver=${SWBA_KERNEL_VERSION:-$(ls /boot/vmlinuz-* | sed 's|/boot/vmlinuz-||' | sort -V | tail -1)}
out=$root/build-kernel
echo "swba: kernel $kver, build in $out"
# Portable x86-64: the VM CPU (qemu TCG) has no AVX2, so no host SIMD flags here.
cmake -S . -B "$out" -DSWBA_KERNEL_TEST=ON -DSWBA_BUILD_TOOLS=ON -DSWBA_PORTABLE=ON > "$out.configure.log" 2>&1 || { cat "$out.configure.log"; exit 1; }
cmake --build "$out" --target swba_kernel_contract swba_fw -j "${JOBS:-2}"
# The same contract suite under ThreadSanitizer: the libgpiod trigger thread, its lock-free
# pulse ring and the capture path, on the real gpio-sim line (the host has no GPIO chip).
tsan=$root/build-kernel-tsan
cmake -S . -B "$tsan" -DSWBA_KERNEL_TEST=ON -DSWBA_BUILD_TOOLS=ON -DSWBA_PORTABLE=ON \
  -DSWBA_SANITIZE=thread -DCMAKE_BUILD_TYPE=RelWithDebInfo > "$tsan.configure.log" 2>&1 || { cat "$tsan.configure.log"; exit 1; }
cmake --build "$tsan" --target swba_kernel_contract -j "${JOBS:-2}"
tests/kernel/build_modules.sh "$kver" "$out/modules"

stage=$out/initramfs
rm -rf "$stage"
mkdir -p "$stage"/{bin,dev,proc,sys,modules,tmp}
cp /bin/busybox "$stage/bin/busybox"
cp "$out/kernel/swba_kernel_contract" "$stage/"
cp "$tsan/kernel/swba_kernel_contract" "$stage/swba_kernel_contract_tsan"
cp "$out/bin/swba_fw" "$stage/"
mkdir -p "$stage/fw"
cp tests/kernel/vivid.yaml "$stage/fw/"
# The binaries are dynamically linked (libspng has no static archive on Debian): ship their
# libraries.
for bin in "$stage/swba_kernel_contract" "$stage/swba_kernel_contract_tsan" "$stage/swba_fw"; do
  for lib in $(ldd "$bin" | grep -oE '/[^ ]+'); do
    mkdir -p "$stage$(dirname "$lib")"
    cp -L "$lib" "$stage$lib"
  done
done
# Module dependencies resolved by modprobe itself, in load order; then ours.
: > "$stage/modules.order"
for ko in $(modprobe -S "$kver" --show-depends -a configfs vivid | awk '/^insmod/ {print $2}'); do
  name=$(basename "$ko")
  [ "$name" = vivid.ko ] && { cp "$ko" "$stage/modules/"; continue; }
  cp "$ko" "$stage/modules/"
  echo "$name" >> "$stage/modules.order"
done
cp "$out/modules/irq_sim.ko" "$out/modules/gpio-sim.ko" "$stage/modules/"
echo irq_sim.ko >> "$stage/modules.order"
echo gpio-sim.ko >> "$stage/modules.order"
install -m 755 tests/kernel/init.sh "$stage/init"
(cd "$stage" && find . | cpio -o -H newc --quiet | gzip -1) > "$out/initrd.gz"

log=$out/vm.log
echo "swba: booting (TCG); serial log in $log"
timeout 900 qemu-system-x86_64 -accel tcg -m 1024 -smp 2 -nographic -no-reboot \
  -kernel "/boot/vmlinuz-$kver" -initrd "$out/initrd.gz" \
  -append "console=ttyS0 panic=-1 quiet loglevel=3" < /dev/null | tee "$log" || true
result=$(grep -aoE 'SWBA-KERNEL-RESULT [0-9]+' "$log" | tail -1 | awk '{print $2}')
if [ "${result:-x}" = "0" ]; then
  echo "swba: test-kernel PASSED (contract suite, its TSan build and swba_fw green on vivid + gpio-sim)"
  exit 0
fi
echo "swba: test-kernel FAILED (result '${result:-none}', see $log)" >&2
exit 1
