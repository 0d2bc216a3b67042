#!/usr/bin/env bash
# The developer entry point. `tools/dev.sh demo` and `tools/dev.sh test` are the README's first two
# commands: each installs the Debian packages it needs (tools/apt-packages.txt), builds, and runs.
#
#   tools/dev.sh deps     install the Debian build and test dependencies (apt-get, as root or via sudo)
#   tools/dev.sh build    configure and build build/ (RelWithDebInfo = Debian's -O2 baseline)
#   tools/dev.sh demo     deps + build + the demo on the embedded emulated Kinect
#   tools/dev.sh test     deps + build + every test: ctest in build/, then the ASan+UBSan build and the
#                         bounded fuzz runs (build-asan/, build-fuzz/)
set -euo pipefail

top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$top"
jobs=${FACEKIOSK_JOBS:-$(nproc)}

as_root() {
	if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi
}

deps() {
	local wanted missing=()
	mapfile -t wanted < <(grep -v -e '^#' -e '^[[:space:]]*$' tools/apt-packages.txt)
	for p in "${wanted[@]}"; do
		dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
	done
	if [ ${#missing[@]} -eq 0 ]; then
		echo "dev.sh: all ${#wanted[@]} Debian packages present"
		return
	fi
	echo "dev.sh: installing ${#missing[@]} Debian packages: ${missing[*]}"
	as_root apt-get update -q
	as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
}

configure() { # dir [cmake args...]
	local dir=$1; shift
	cmake -S . -B "$dir" -G Ninja -DFACEKIOSK_WERROR=ON "$@" >/dev/null
}

build() {
	configure build -DCMAKE_BUILD_TYPE=RelWithDebInfo
	cmake --build build -j "$jobs"
}

demo() {
	deps
	build
	cmake --build build --target demo-recording
	# The emulated camera runs SCHED_FIFO 5 where allowed (root): above the machine's other load, below
	# the appliance's frame path (10..12), as a real Kinect costs the host no CPU (docs/threading.md).
	local emu=(build/bin/facekiosk-emulator)
	chrt -f 5 true 2>/dev/null && emu=(chrt -f 5 build/bin/facekiosk-emulator)
	# 1. The driver: stream the synthetic visitor from the emulated Kinect and report what arrives.
	"${emu[@]}" --recording build/demo-recording --pace --loop -- \
		build/bin/facekiosk probe --frames 90
	# 2. The appliance: the same emulated Kinect -> face pipeline -> the default avatars, in a window when
	#    a display exists, else into a video file whose path it prints. The USB thread runs SCHED_FIFO
	#    (runtime.realtime_priority) so that the pipeline's CPU load cannot starve the iso stream. The
	#    avatars are the packages the build made (not installed ones, which would be generated again).
	"${emu[@]}" --recording build/demo-recording --pace --loop -- \
		build/bin/facekioskd --demo build/facekiosk-demo.avi --set camera.source=kinect \
		--set avatar.directory=build/share/facekiosk/avatars --set runtime.realtime_priority=10 --duration 20
}

# The libFuzzer targets (tests/*/fuzz/): parsers of iso packets, command replies and the configuration.
fuzzers=(facekiosk-fuzz-packets facekiosk-fuzz-replies facekiosk-fuzz-config)

run_tests() {
	deps
	build
	local status=0
	echo "== ctest: build/ (RelWithDebInfo) =="
	# Includes the VM boot test (label vm, RUN_SERIAL, 10-25 min with an empty image cache; see
	# docs/packaging.md). FACEKIOSK_VM=0 tools/dev.sh test makes it skip.
	ctest --test-dir build --output-on-failure -j "$jobs" || status=1

	echo "== ctest: build-asan/ (AddressSanitizer + UndefinedBehaviorSanitizer, driver) =="
	configure build-asan -DCMAKE_BUILD_TYPE=Debug -DFACEKIOSK_SANITIZE=address,undefined \
		-DFACEKIOSK_DRIVER_ONLY=ON -DFACEKIOSK_BUILD_BENCHMARKS=OFF
	cmake --build build-asan -j "$jobs"
	ASAN_OPTIONS=detect_leaks=1:verify_asan_link_order=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
		ctest --test-dir build-asan --output-on-failure -j "$jobs" -L 'unit|replay' || status=1

	echo "== ctest: build-fuzz/ (libFuzzer, bounded runs) =="
	# The whole tree is configured (the configuration parser lives in appliance/), but only the fuzz
	# targets are built: clang builds nothing else.
	CC=clang CXX=clang++ configure build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFACEKIOSK_BUILD_FUZZERS=ON \
		-DFACEKIOSK_BUILD_BENCHMARKS=OFF
	cmake --build build-fuzz -j "$jobs" --target "${fuzzers[@]}"
	ctest --test-dir build-fuzz --output-on-failure -L fuzz || status=1
	return $status
}

case "${1:-}" in
deps) deps ;;
build) build ;;
demo) demo ;;
test) run_tests ;;
*)
	sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
	exit 2
	;;
esac
