#!/usr/bin/env bash
# tests/vm/build-gpio-sim.sh KVER: build gpio-sim.ko out of tree for the guest kernel KVER.
#
# Debian's 6.1 kernel has CONFIG_GPIO_SIM and CONFIG_IRQ_SIM unset. The module is built from
# Debian's linux-source-6.1 (drivers/gpio/gpio-sim.c, drivers/gpio/gpiolib.h, kernel/irq/irq_sim.c)
# against linux-headers-KVER, with irq_sim.c linked into the module and its one call of the
# unexported irq_to_desc() replaced by generic_handle_irq() (equivalent: irq_sim_domain_map() already
# installs handle_simple_irq as the flow handler). Cached in $FACEKIOSK_VM_CACHE; prints the .ko path.
set -euo pipefail

kver=${1:?usage: build-gpio-sim.sh KVER}
cache=${FACEKIOSK_VM_CACHE:-/var/cache/facekiosk-vm}
src=/usr/src/linux-source-6.1.tar.xz
kdir=/usr/src/linux-headers-$kver
[ -r "$src" ] || { echo "build-gpio-sim.sh: $src missing (apt-get install linux-source-6.1)" >&2; exit 1; }
[ -d "$kdir" ] || { echo "build-gpio-sim.sh: $kdir missing (apt-get install linux-headers-$kver)" >&2; exit 1; }
srcver=$(dpkg-query -W -f '${Version}' linux-source-6.1)
key=$( (cat "$0"; echo "$kver|$srcver") | sha256sum | cut -c1-16)
out=$cache/gpio-sim-$key/gpio-sim.ko
if [ -f "$out" ]; then
	echo "$out"
	exit 0
fi

mkdir -p "$cache"
work=$(mktemp -d "$cache/gpio-sim.XXXXXX")
trap 'rm -rf "$work"' EXIT
tar -xJf "$src" -C "$work" --strip-components=3 \
	linux-source-6.1/drivers/gpio/gpio-sim.c \
	linux-source-6.1/drivers/gpio/gpiolib.h \
	linux-source-6.1/kernel/irq/irq_sim.c
# The module is called gpio-sim and has two objects: the simulator gets another name.
mv "$work/gpio-sim.c" "$work/gpio-sim-core.c"
sed -i 's/handle_simple_irq(irq_to_desc(irqnum));/generic_handle_irq(irqnum);/' "$work/irq_sim.c"
grep -q 'generic_handle_irq(irqnum);' "$work/irq_sim.c" ||
	{ echo "build-gpio-sim.sh: the irq_sim.c fix did not apply to linux-source $srcver" >&2; exit 1; }
printf 'obj-m := gpio-sim.o\ngpio-sim-y := gpio-sim-core.o irq_sim.o\n' > "$work/Kbuild"
make -s -C "$kdir" M="$work" modules >&2
mkdir -p "$(dirname "$out")"
cp "$work/gpio-sim.ko" "$out"
echo "$out"
