#!/usr/bin/env bash
# Builds gpio-sim and irq_sim as out-of-tree modules for Debian's kernel, which ships
# neither (CONFIG_GPIO_SIM and CONFIG_IRQ_SIM are off). Sources come from Debian's
# linux-source-6.1; two changes make irq_sim loadable as a module:
#   - MODULE_LICENSE("GPL") (a module without it cannot use GPL-only symbols),
#   - generic_handle_irq(irq) instead of handle_simple_irq(irq_to_desc(irq)):
#     irq_to_desc is not exported to modules; generic_handle_irq runs the same handler.
# Usage: build_modules.sh KERNEL_VERSION OUT_DIR
set -euo pipefail
kver=$1
out=$2
src_tar=/usr/src/linux-source-6.1.tar.xz
build=/lib/modules/$kver/build
[ -f "$src_tar" ] || { echo "build_modules: $src_tar missing (tools/install_deps.sh kernel)" >&2; exit 1; }
[ -d "$build" ] || { echo "build_modules: $build missing (linux-headers-$kver)" >&2; exit 1; }
mkdir -p "$out"
if [ ! -f "$out/gpio-sim.ko" ] || [ ! -f "$out/irq_sim.ko" ]; then
  tmp=$out/src
  rm -rf "$tmp"
  mkdir -p "$tmp"
  tar -xJf "$src_tar" -C "$tmp" --strip-components=1 \
    linux-source-6.1/drivers/gpio/gpio-sim.c linux-source-6.1/drivers/gpio/gpiolib.h \
    linux-source-6.1/kernel/irq/irq_sim.c
  cp "$tmp/drivers/gpio/gpio-sim.c" "$tmp/drivers/gpio/gpiolib.h" "$out/"
  sed -e 's/handle_simple_irq(irq_to_desc(irqnum));/generic_handle_irq(irqnum);/' \
      -e 's|#include <linux/slab.h>|#include <linux/slab.h>\n#include <linux/module.h>|' \
      "$tmp/kernel/irq/irq_sim.c" > "$out/irq_sim.c"
  grep -q 'generic_handle_irq(irqnum)' "$out/irq_sim.c" || { echo "build_modules: irq_sim.c patch did not apply" >&2; exit 1; }
  printf '\nMODULE_LICENSE("GPL");\nMODULE_DESCRIPTION("interrupt simulator (out-of-tree build for swba tests)");\n' >> "$out/irq_sim.c"
  printf 'obj-m := irq_sim.o gpio-sim.o\n' > "$out/Kbuild"
  make -s -C "$build" M="$(cd "$out" && pwd)" modules
fi
ls -l "$out/irq_sim.ko" "$out/gpio-sim.ko"
