#!/usr/bin/env bash
# tests/vm/build-image.sh DEB: the guest image of the boot test, cached outside the checkout.
#
# A minimal Debian 12 (debootstrap --variant=minbase, bookworm, from the Debian mirror this machine's
# apt uses), the guest kernel linux-image-KVER (KVER: the linux-headers-*-amd64 installed here, so
# that gpio-sim builds against the same kernel), usbip, gpiod, and the runtime dependencies of DEB
# (the facekiosk package itself is NOT installed: the guest installs and purges it). The image is
# kept in $FACEKIOSK_VM_CACHE (default /var/cache/facekiosk-vm) under a key that hashes this script,
# the harness unit, KVER and DEB's Depends, so repeated runs reuse it. Prints the image directory
# (disk.img, vmlinuz, initrd.img, kver) as the last line of stdout. Needs root, debootstrap, mkfs.ext4.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
. "$here/mirrors.sh"
deb=${1:?usage: build-image.sh facekiosk_VERSION_amd64.deb}
cache=${FACEKIOSK_VM_CACHE:-/var/cache/facekiosk-vm}

kver=$(ls -d /usr/src/linux-headers-*-amd64 2>/dev/null | sed 's|.*/linux-headers-||' | sort -V | tail -1)
[ -n "$kver" ] || { echo "build-image.sh: no linux-headers-*-amd64 installed" >&2; exit 1; }
depends=$(dpkg-deb -f "$deb" Depends)
# The guest's own tools: usbip (vhci-hcd), libgpiod's tools for gpio-sim, and what the checks use.
guest_pkgs="systemd systemd-sysv udev kmod dbus usbip usbutils gpiod libgpiod2 iproute2 procps
	initramfs-tools zstd apt ca-certificates libusb-1.0-0 libspdlog1.10 libfmt9"
key=$( (cat "$0" "$here/harness.service" "$here/mirrors.sh"; echo "$kver|$depends|$guest_pkgs") |
	sha256sum | cut -c1-16)
out=$cache/$key
if [ -f "$out/disk.img" ]; then
	echo "build-image.sh: cached image $out" >&2
	echo "$out"
	exit 0
fi

mirror=$(debian_mirror)
[ -n "$mirror" ] || { echo "build-image.sh: no Debian bookworm mirror in /etc/apt/sources.list*" >&2; exit 1; }
mkdir -p "$cache"
work=$(mktemp -d "$cache/build.XXXXXX")
root=$work/rootfs
cleanup() {
	umount "$root/proc" 2>/dev/null || true
	umount "$root/sys" 2>/dev/null || true
	rm -rf "$work"
}
trap cleanup EXIT
t0=$SECONDS
step() { echo "build-image.sh: [$((SECONDS - t0)) s] $*" >&2; }

step "debootstrap bookworm from $mirror"
debootstrap --variant=minbase --include=systemd,systemd-sysv,udev,kmod bookworm "$root" "$mirror" >&2
debian_sources | awk '{ printf "deb %s %s main\n", $1, $2 }' > "$root/etc/apt/sources.list"
mount -t proc proc "$root/proc"
mount -t sysfs sysfs "$root/sys"
# Nothing starts inside the chroot.
printf '#!/bin/sh\nexit 101\n' > "$root/usr/sbin/policy-rc.d"
chmod +x "$root/usr/sbin/policy-rc.d"
in_root() { chroot "$root" env DEBIAN_FRONTEND=noninteractive LC_ALL=C.UTF-8 "$@"; }

step "guest packages"
in_root apt-get update -q >&2
# shellcheck disable=SC2086
in_root apt-get install -y -q --no-install-recommends $guest_pkgs >&2
# The initramfs only has to mount a virtio disk: a short module list instead of MODULES=most makes
# it small and quick to build (it was the slowest step of the image build).
printf 'MODULES=list\nCOMPRESS=zstd\n' > "$root/etc/initramfs-tools/conf.d/facekiosk-vm.conf"
printf '%s\n' virtio_pci virtio_blk ext4 crc32c_generic >> "$root/etc/initramfs-tools/modules"
step "kernel linux-image-$kver"
in_root apt-get install -y -q --no-install-recommends "linux-image-$kver" >&2
step "runtime dependencies of $(basename "$deb"): $depends"
in_root apt-get satisfy -y -q --no-install-recommends "$depends" >&2
in_root apt-get clean
# Without package lists apt in the guest knows only what is installed: `apt-get install ./deb` then
# resolves against the dpkg status alone, which is much quicker under TCG (and there is no network).
rm -rf "$root"/var/lib/apt/lists/*
rm -f "$root/usr/sbin/policy-rc.d"

step "configuration"
echo facekiosk-vm > "$root/etc/hostname"
printf '127.0.0.1 localhost\n127.0.1.1 facekiosk-vm\n' > "$root/etc/hosts"
echo '/dev/vda / ext4 defaults,noatime 0 1' > "$root/etc/fstab"
chroot "$root" passwd -d root >/dev/null
install -m 0644 "$here/harness.service" "$root/etc/systemd/system/facekiosk-vm-harness.service"
ln -sf /etc/systemd/system/facekiosk-vm-harness.service \
	"$root/etc/systemd/system/multi-user.target.wants/facekiosk-vm-harness.service"
cp "$root/boot/vmlinuz-$kver" "$work/vmlinuz"
cp "$root/boot/initrd.img-$kver" "$work/initrd.img"
echo "$kver" > "$work/kver"
umount "$root/proc" "$root/sys"

step "mkfs.ext4 -d"
mkfs.ext4 -q -F -L root -d "$root" "$work/disk.img" 4G
rm -rf "$root"
rm -rf "$out"
mv "$work" "$out"
trap - EXIT
step "image ready: $out ($(du -sh "$out/disk.img" | cut -f1) used)"
echo "$out"
