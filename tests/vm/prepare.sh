#!/usr/bin/env bash
# tests/vm/prepare.sh WORKDIR USBIP_SERVER [BUILD_DIR]: everything the boot test needs before QEMU
# starts.
#   1. the .deb: $FACEKIOSK_VM_DEB if set; else packaging/build-deb.sh into WORKDIR/deb, with
#      --prebuilt BUILD_DIR when that build has the daemon and the CLI built (no second compile),
#      or a full package build when it has not (or FACEKIOSK_VM_FULL_BUILD=1)
#   2. the guest image (build-image.sh, cached outside the checkout)
#   3. gpio-sim.ko for the guest kernel (build-gpio-sim.sh, cached)
#   4. WORKDIR/share, the guest's 9p share: the .deb, guest-run.sh, the USB/IP server, gpio-sim.ko and
#      the demo recording (BUILD_DIR/demo-recording, rendered when absent)
# Writes WORKDIR/prepare.env (image=..., kver=...) and the duration of each step to WORKDIR/timings.txt.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
top=$(cd "$here/../.." && pwd)
work=$(realpath -m "${1:?usage: prepare.sh WORKDIR USBIP_SERVER}")
server=${2:?usage: prepare.sh WORKDIR USBIP_SERVER}
build=${3:-}
mkdir -p "$work"
: > "$work/timings.txt"
timed() { # label command... (keeps the command's exit status: callers test it with ||)
	local t0=$SECONDS rc=0
	"${@:2}" || rc=$?
	echo "$1 $((SECONDS - t0)) s" >> "$work/timings.txt"
	return $rc
}

if [ -n "${FACEKIOSK_VM_DEB:-}" ]; then
	deb=$FACEKIOSK_VM_DEB
else
	mode=()
	if [ -n "$build" ] && [ -x "$build/bin/facekioskd" ] && [ -x "$build/bin/facekiosk" ] &&
		[ "${FACEKIOSK_VM_FULL_BUILD:-0}" != 1 ]; then
		mode=(--prebuilt "$build")
	fi
	timed build-deb "$top/packaging/build-deb.sh" "${mode[@]}" "$work/deb" > "$work/build-deb.log" 2>&1 ||
		{ tail -30 "$work/build-deb.log" >&2; exit 1; }
	deb=$(ls "$work"/deb/facekiosk_*.deb | grep -v dbgsym | head -1)
fi
timed build-image "$here/build-image.sh" "$deb" > "$work/build-image.out" 2> "$work/build-image.log" ||
	{ tail -30 "$work/build-image.log" >&2; exit 1; }
image=$(tail -1 "$work/build-image.out")
kver=$(cat "$image/kver")
timed build-gpio-sim "$here/build-gpio-sim.sh" "$kver" > "$work/gpio-sim.out" 2> "$work/gpio-sim.log" ||
	{ tail -30 "$work/gpio-sim.log" >&2; exit 1; }
ko=$(tail -1 "$work/gpio-sim.out")

share=$work/share
rm -rf "$share"
mkdir -p "$share/out"
cp "$deb" "$share/"
cp "$here/guest-run.sh" "$share/guest-run.sh"
cp "$server" "$share/facekiosk-usbip-kinect"
cp "$ko" "$share/gpio-sim.ko"
# The demo's synthetic visitor (a fakenect recording of the project's own head, rendered by the build
# tree's facekiosk synth), served by the guest's USB/IP Kinect so that the installed service has a face
# to track. Without a build tree (FACEKIOSK_VM_DEB alone) the guest serves the emulator's test scene.
if [ -n "$build" ] && [ -x "$build/bin/facekiosk" ]; then
	if [ ! -f "$build/demo-recording/INDEX.txt" ]; then
		timed demo-recording cmake --build "$build" --target demo-recording > "$work/demo-recording.log" 2>&1 ||
			{ tail -30 "$work/demo-recording.log" >&2; exit 1; }
	fi
	cp -r "$build/demo-recording" "$share/demo-recording"
fi
# FACEKIOSK_VM_AVATARS="ada,pip,builtin": run the service checks with these avatar.names.
if [ -n "${FACEKIOSK_VM_AVATARS:-}" ]; then
	echo "[\"${FACEKIOSK_VM_AVATARS//,/\", \"}\"]" > "$share/avatar-names"
fi
printf 'image=%s\nkver=%s\ndeb=%s\n' "$image" "$kver" "$deb" > "$work/prepare.env"
cat "$work/timings.txt"
