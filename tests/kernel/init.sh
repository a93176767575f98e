#!/bin/busybox sh
# PID 1 of the test VM: load vivid (two capture nodes) and gpio-sim (one bank, 8 lines),
# run the HAL contract suite on them, print the result for the host, power off.
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev
for m in $(cat /modules.order); do
  insmod "/modules/$m" || echo "swba-vm: insmod $m failed"
done
insmod /modules/vivid.ko n_devs=2 node_types=0x1,0x1 || echo "swba-vm: insmod vivid failed"
mount -t configfs none /sys/kernel/config
cfg=/sys/kernel/config/gpio-sim/swba
mkdir -p $cfg/bank0
echo 8 > $cfg/bank0/num_lines
echo 1 > $cfg/live
chip=$(cat $cfg/bank0/chip_name)
dev=$(cat $cfg/dev_name)
sleep 1
ls -l /dev/video* /dev/gpiochip* 2>&1
export SWBA_V4L2_LEFT=/dev/video0 SWBA_V4L2_RIGHT=/dev/video1
export SWBA_VIVID_SYSFS=/sys/bus/platform/drivers/vivid
export SWBA_GPIO_CHIP=/dev/$chip
export SWBA_GPIO_SIM_LINE1=/sys/devices/platform/$dev/$chip/sim_gpio1/pull
echo "swba-vm: gpio-sim chip $chip ($dev), line 1 pull at $SWBA_GPIO_SIM_LINE1"
/swba_kernel_contract --durations yes
rc=$?
# The trigger line (0) loops back through gpio-sim: its value attribute must read 0 when idle.
echo "swba-vm: trigger line value after the suite: $(cat /sys/devices/platform/$dev/$chip/sim_gpio0/value)"
echo "SWBA-KERNEL-RESULT $rc"
poweroff -f
