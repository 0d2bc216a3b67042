#!/bin/sh
# The guest side of tests/vm/driver-cpu.sh (copied into the 9p share as guest-run.sh, which the image's
# harness unit runs). The emulated Kinect is served by facekiosk-usbip-kinect inside the guest and
# attached through vhci-hcd, so both clients talk to a real usbfs of the guest kernel. Then, in
# alternating rounds on the same attached device, our client and libfreenect's client each stream
# depth+colour until FRAMES frames of each arrived. Each round prints
#   FKVM-CPU client=<ours|freenect> round=<n> cpu_s=.. wall_s=.. frames_depth=.. frames_rgb=.. threads=..
#            server_ticks=.. guest_busy_idle_ticks=..
# (the client's line: cpu_s its own getrusage user+sys from its first frame to the last, threads each
# thread's user+sys ms since it started; then the server's ticks and the whole guest's busy:idle ticks
# over the run, in 10 ms ticks).
H=/mnt/host
T=$(mktemp -d)
. $H/params.env             # FRAMES, ROUNDS
note() { echo "--- [$(cut -d' ' -f1 /proc/uptime)] $*"; }

# Binaries off the 9p share onto the guest's disk: no 9p page faults inside the measurement.
cp $H/facekiosk-usbip-kinect $H/driver-cpu-client $H/freenect-cpu-client $T/
mkdir -p $T/lib
cp $H/lib/* $T/lib/

modprobe vhci-hcd || { echo "FKVM-CPU-ERROR modprobe vhci-hcd"; exit 1; }
$T/facekiosk-usbip-kinect --stats $T/usbip.stats > $T/server.log 2>&1 &
SERVER_PID=$!
n=0
until usbip list -r 127.0.0.1 > /dev/null 2>&1; do
	n=$((n + 1)); [ $n -gt 40 ] && { echo "FKVM-CPU-ERROR no USB/IP server"; exit 1; }
	sleep 0.5
done
usbip attach -r 127.0.0.1 -b 1-1 && usbip attach -r 127.0.0.1 -b 1-2 ||
	{ echo "FKVM-CPU-ERROR usbip attach"; exit 1; }
n=0
until [ -e /sys/bus/usb/devices/1-1/idProduct ] && [ -e /sys/bus/usb/devices/1-2/idProduct ]; do
	n=$((n + 1)); [ $n -gt 40 ] && { echo "FKVM-CPU-ERROR devices did not appear"; exit 1; }
	sleep 0.5
done
udevadm settle -t 20
# No gspca_kinect in this image's running set, but make sure nothing holds the camera interface.
modprobe -r gspca_kinect 2>/dev/null
note "attached: $(lsusb | grep 045e | tr '\n' ' ')"
echo "FKVM-CPU-INFO kernel=$(uname -r) cpus=$(nproc) frames=$FRAMES rounds=$ROUNDS"

# ticks PID: user+sys ticks of a whole process
ticks() { s=$(cat /proc/$1/stat); set -- ${s##*) }; echo $((${12} + ${13})); }
# cpu: "busy idle" ticks of the whole guest from /proc/stat
cpu() { awk '$1 == "cpu" { print $2 + $3 + $4 + $7 + $8, $5 + $6 }' /proc/stat; }

run() { # name command...
	name=$1; shift
	srv0=$(ticks $SERVER_PID); cpu0=$(cpu)
	"$@" > $T/out.txt 2> $T/err.txt
	rc=$?
	srv1=$(ticks $SERVER_PID); cpu1=$(cpu)
	guest="server_ticks=$((srv1 - srv0)) guest_busy_idle_ticks=$(echo $cpu0 $cpu1 | awk '{ print $3 - $1 ":" $4 - $2 }')"
	line=$(grep '^cpu_s=' $T/out.txt | tail -1)
	if [ $rc -ne 0 ] || [ -z "$line" ]; then
		echo "FKVM-CPU-ERROR client=$name round=$round rc=$rc $(tail -3 $T/err.txt | tr '\n' ' ')"
	else
		echo "FKVM-CPU client=$name round=$round $line $guest"
	fi
}

round=1
while [ $round -le $ROUNDS ]; do
	run ours $T/driver-cpu-client $FRAMES
	run freenect env LD_LIBRARY_PATH=$T/lib $T/freenect-cpu-client $FRAMES
	round=$((round + 1))
done
cp $T/usbip.stats $H/out/usbip.stats 2>/dev/null
echo "FKVM-CPU-SERVER $(tr '\n' ' ' < $T/usbip.stats)"
kill $SERVER_PID 2>/dev/null
exit 0
