#!/usr/bin/env bash
# tests/vm/driver-cpu.sh [BUILD_DIR] [FRAMES] [ROUNDS]: driver CPU against libfreenect where usbfs is
# real. Boots the cached guest image of the boot test (QEMU TCG, Debian's kernel) with a 9p share
# holding the USB/IP Kinect (BUILD_DIR/bin/facekiosk-usbip-kinect), our client
# (BUILD_DIR/tests/facekiosk-bench-driver-cpu-client), libfreenect's client
# (BUILD_DIR/tests/facekiosk-bench-freenect-cpu-client) with this machine's libfreenect.so.0.5, and
# tests/vm/driver-cpu-guest.sh as the guest's harness script. In the guest, both clients stream
# depth+colour from the same attached device, alternating, ROUNDS rounds each of FRAMES frame pairs.
# Prints each round, then the medians and the ratio ours/libfreenect of user+sys per frame pair.
# TCG inflates every absolute number; the ratio of the two clients in one boot is the figure.
# Not a CI test (docs/PERFORMANCE.md "Driver"). Needs qemu-system-x86_64 and an image built by
# tests/vm/build-image.sh (the boot test's prepare step): $FACEKIOSK_VM_IMAGE, else the newest in
# $FACEKIOSK_VM_CACHE (default /var/cache/facekiosk-vm). Artifacts in BUILD_DIR/vm-driver-cpu-MODE/.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
build=$(realpath "${1:-$here/../../build}")
frames=${2:-150}
rounds=${3:-3}
cache=${FACEKIOSK_VM_CACHE:-/var/cache/facekiosk-vm}
image=${FACEKIOSK_VM_IMAGE:-$(ls -td "$cache"/*/ 2>/dev/null | while read -r d; do
	[ -f "$d/disk.img" ] && [ -f "$d/vmlinuz" ] && { echo "${d%/}"; break; }; done)}
[ -n "$image" ] && [ -f "$image/disk.img" ] ||
	{ echo "driver-cpu.sh: no guest image in $cache (run the boot test's tests/vm/prepare.sh once)" >&2; exit 1; }
server=$build/bin/facekiosk-usbip-kinect
ours=$build/tests/facekiosk-bench-driver-cpu-client
theirs=$build/tests/facekiosk-bench-freenect-cpu-client
for f in "$server" "$ours" "$theirs"; do
	[ -x "$f" ] || { echo "driver-cpu.sh: $f missing (build facekiosk-usbip-kinect and facekiosk-bench-driver-cpu)" >&2; exit 1; }
done
libfreenect=$(ldd "$theirs" | awk '/libfreenect\.so/ { print $3 }')
[ -f "$libfreenect" ] || { echo "driver-cpu.sh: libfreenect.so not found (libfreenect-dev)" >&2; exit 1; }

mode=${FACEKIOSK_VM_ACCEL:-icount}
work=$build/vm-driver-cpu-$mode
share=$work/share
rm -rf "$share"
mkdir -p "$share/out" "$share/lib"
cp "$server" "$share/facekiosk-usbip-kinect"
cp "$ours" "$share/driver-cpu-client"
cp "$theirs" "$share/freenect-cpu-client"
cp -L "$libfreenect" "$share/lib/$(basename "$libfreenect")"
cp "$here/driver-cpu-guest.sh" "$share/guest-run.sh"
printf 'FRAMES=%s\nROUNDS=%s\n' "$frames" "$rounds" > "$share/params.env"
serial=$work/serial.log
rm -f "$serial"

echo "driver-cpu.sh: image $image, $rounds rounds x $frames frame pairs per client; host load $(cut -d' ' -f1-3 /proc/loadavg)" >&2
# The boot test's machine (tests/vm/vm_boot_test.cpp) without display and QMP. Default: one vCPU with
# -icount shift=0, so the guest's clock advances one nanosecond per guest instruction while it runs:
# guest CPU time is then an instruction count, independent of the host's load, and the paced server
# (inside the guest, on the guest's clock) still delivers 30 fps of guest time.
# FACEKIOSK_VM_ACCEL=mttcg: the boot test's two vCPUs on wall-clock time instead (noisy under load).
if [ "$mode" = mttcg ]; then
	accel=(-accel tcg,thread=multi -smp 2)
else
	accel=(-accel tcg -icount shift=0,sleep=on -smp 1)
fi
echo "driver-cpu.sh: qemu ${accel[*]}" >&2
timeout "${FACEKIOSK_VM_TIMEOUT_S:-1500}" qemu-system-x86_64 "${accel[@]}" -m 2048 -cpu max \
	-machine q35 -no-reboot -display none -vga none -monitor none \
	-kernel "$image/vmlinuz" -initrd "$image/initrd.img" \
	-append "root=/dev/vda rw console=ttyS0,115200 panic=-1 facekiosk.vm=1 systemd.mask=serial-getty@ttyS0.service systemd.show_status=0 loglevel=4" \
	-drive "file=$image/disk.img,if=virtio,format=raw,snapshot=on" \
	-virtfs "local,path=$share,mount_tag=host,security_model=none,id=host" \
	-nic none -serial "file:$serial" > "$work/qemu.log" 2>&1 || true

grep -a -o 'FKVM-CPU.*' "$serial" | tr -d '\r' > "$work/results.txt" || true
cat "$work/results.txt"
awk '
function median(a, n,   i, j, t) {
	for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++) if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }
	return n % 2 ? a[(n + 1) / 2] : (a[n / 2] + a[n / 2 + 1]) / 2
}
$1 == "FKVM-CPU" {
	for (i = 2; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
	c = v["client"]; pairs = v["frames_depth"] < v["frames_rgb"] ? v["frames_depth"] : v["frames_rgb"]
	n[c]++; perPair[c, n[c]] = 1000 * v["cpu_s"] / pairs; perSec[c, n[c]] = v["cpu_s"] / v["wall_s"]
	fps[c, n[c]] = pairs / v["wall_s"]
}
END {
	if (!n["ours"] || !n["freenect"]) { print "driver-cpu.sh: no complete round of both clients"; exit 1 }
	for (k = 1; k <= 2; k++) {
		c = k == 1 ? "ours" : "freenect"
		for (i = 1; i <= n[c]; i++) { a[i] = perPair[c, i]; b[i] = perSec[c, i]; f[i] = fps[c, i] }
		mp[c] = median(a, n[c]); ms[c] = median(b, n[c]); mf[c] = median(f, n[c])
		printf "%-8s rounds=%d median user+sys %.3f ms per frame pair, %.4f s per s, %.1f pairs/s\n", c, n[c], mp[c], ms[c], mf[c]
	}
	printf "ratio ours/libfreenect: %.3f per frame pair, %.3f per second\n", mp["ours"] / mp["freenect"], ms["ours"] / ms["freenect"]
}' "$work/results.txt"
