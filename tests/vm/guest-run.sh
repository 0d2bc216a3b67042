#!/bin/sh
# The boot test, inside the guest (run by facekiosk-vm-harness.service from the host's 9p share).
# Each check prints one line "FKVM-RESULT <check> PASS|FAIL|SKIP <why>", which the host parses from
# the serial console; "FKVM-TIME <what> <uptime s>" lines give the timings. The checks run in order,
# on one boot: install+purge on the clean image first, then the installed service against the
# emulated Kinect (USB/IP), the gpio-sim buttons, the watchdog, unplug/replug, the display, and
# finally the failed-units and ordering-cycle checks over the whole boot.
H=/mnt/host
O=$H/out               # logs copied back to the host
T=$(mktemp -d)
mkdir -p "$O"
DEB=$(ls $H/facekiosk_*.deb | head -1)
SERVER=$H/facekiosk-usbip-kinect
STATS=$T/usbip.stats
REC=                   # the demo recording the USB/IP Kinect serves, when the share has one
# The restart includes a whole start-up: with GL avatars that is 40-90 s in a TCG guest on a loaded host.
WATCHDOG_WAIT_S=150

uptime_s() { cut -d' ' -f1 /proc/uptime; }
result() { echo "FKVM-RESULT $1 $2 $3"; }
timing() { echo "FKVM-TIME $1 $(uptime_s)"; }
note() { echo "--- [$(uptime_s)] $*"; }
stat_of() { sed -n "s/^$1=//p" "$STATS" 2>/dev/null | head -1; }
# wait_for SECONDS COMMAND...: poll every 0.5 s until COMMAND succeeds, for SECONDS of uptime
# (not a count of polls: a slow COMMAND must not stretch the wait)
wait_for() {
	_end=$(($(cut -d. -f1 /proc/uptime) + $1)); shift
	while [ "$(cut -d. -f1 /proc/uptime)" -lt $_end ]; do
		"$@" >/dev/null 2>&1 && return 0
		sleep 0.5
	done
	return 1
}
# Bounded: a hung service must fail its check, not stall the harness (and so the boot) for good.
prop() { timeout 20 systemctl show -p "$2" --value "$1"; }
have_daemon() { [ -x /usr/sbin/facekioskd ]; }
# hung_report PID: where each thread of PID is (state, kernel wait channel and stack), and the
# kernel's list of blocked tasks, to the console and to out/hung-<PID>.txt.
hung_report() {
	{
		echo "core_pattern $(cat /proc/sys/kernel/core_pattern); $(grep -i core /proc/$1/limits)"
		for t in /proc/$1/task/*; do
			echo "thread $(basename $t) $(cat $t/comm) state $(awk '{print $3}' $t/stat) wchan $(cat $t/wchan)"
			sed 's/^/    /' $t/stack 2>/dev/null
		done
		grep -E 'VmRSS|VmSize|Threads' /proc/$1/status
		free -m
	} > $O/hung-$1.txt 2>&1
	sed "s/^/FKVM-HUNG /" $O/hung-$1.txt
	echo w > /proc/sysrq-trigger 2>/dev/null
	dmesg | tail -80 | sed "s/^/FKVM-HUNG dmesg /"
}

timing harness-start
echo "FKVM-INFO kernel $(uname -r) multi-user-us $(prop multi-user.target ActiveEnterTimestampMonotonic)"

# A listing of what the package could leave behind: everything on the root file system except
# the package manager's own records, logs, caches and the harness's scratch space.
snapshot() {
	find / -xdev \( -path /proc -o -path /sys -o -path /dev -o -path /run -o -path /tmp -o -path /mnt \
		-o -path /var/lib/dpkg -o -path /var/lib/apt -o -path /var/cache -o -path /var/log \
		-o -path /var/tmp -o -path /var/lib/systemd/timers -o -path /var/lib/systemd/catalog \) -prune \
		-o -print | sort
	getent passwd | cut -d: -f1 | sed 's/^/user:/' | sort
	getent group | cut -d: -f1 | sed 's/^/group:/' | sort
	systemctl list-unit-files --no-legend --no-pager | awk '{print "unit:" $1}' | sort
}

apt_install() {
	# No network in the guest: the image has the dependencies, apt only installs the file.
	DEBIAN_FRONTEND=noninteractive apt-get install -y -q "$DEB" > $T/apt.log 2>&1
}

# ------------------------------------------------------------------------------------------------
note "install + purge on the clean image"
if [ -z "$DEB" ]; then
	result install-purge FAIL "no facekiosk_*.deb in the share"
else
	snapshot > $T/before.txt
	if apt_install; then
		installed_ok=yes
		getent passwd facekiosk > /dev/null || installed_ok="no user facekiosk"
		[ -f /lib/systemd/system/facekiosk.service ] || installed_ok="no unit file"
		timing installed
		DEBIAN_FRONTEND=noninteractive apt-get purge -y -q facekiosk > $T/purge.log 2>&1
		purge_rc=$?
		systemctl daemon-reload
		snapshot > $T/after.txt
		comm -13 $T/before.txt $T/after.txt > $T/left.txt
		if [ "$installed_ok" != yes ]; then
			result install-purge FAIL "after install: $installed_ok"
		elif [ $purge_rc -ne 0 ]; then
			result install-purge FAIL "apt-get purge exited $purge_rc: $(tail -3 $T/purge.log | tr '\n' ' ')"
		elif [ -s $T/left.txt ]; then
			result install-purge FAIL "left behind: $(head -20 $T/left.txt | tr '\n' ' ')"
		else
			result install-purge PASS "$(wc -l < $T/before.txt) paths/users/groups/units before and after"
		fi
		cp $T/apt.log $O/apt-install-1.log; cp $T/purge.log $O/apt-purge.log
	else
		result install-purge FAIL "apt-get install ./deb failed: $(tail -3 $T/apt.log | tr '\n' ' ')"
		cp $T/apt.log $O/apt-install-1.log
	fi
fi
timing purged

# ------------------------------------------------------------------------------------------------
note "gpio-sim: the button bank (created before the service starts: buttons.chip = gpiochip0)"
gpio_ok=no
C=/sys/kernel/config/gpio-sim/facekiosk-buttons
mountpoint -q /sys/kernel/config || mount -t configfs none /sys/kernel/config
modprobe configfs 2>/dev/null
if ! insmod $H/gpio-sim.ko 2> $T/insmod.txt; then
	result gpio FAIL "insmod gpio-sim.ko: $(cat $T/insmod.txt)"
else
	mkdir -p $C/bank0
	echo 4 > $C/bank0/num_lines
	i=0
	for n in FACEKIOSK_NEXT_PERSON FACEKIOSK_PREVIOUS_PERSON FACEKIOSK_NEXT_AVATAR FACEKIOSK_RESTART_LEARNING; do
		mkdir -p $C/bank0/line$i; echo $n > $C/bank0/line$i/name; i=$((i + 1))
	done
	echo 1 > $C/live
	CHIP=$(cat $C/bank0/chip_name)
	SIM=/sys/devices/platform/$(cat $C/dev_name)/$CHIP
	# Buttons are active low: released = pulled up.
	for i in 0 1 2 3; do echo pull-up > $SIM/sim_gpio$i/pull; done
	udevadm settle -t 10
	gpio_ok=yes
	note "gpio-sim chip $CHIP: $(gpiodetect | tr '\n' ' ')"
fi

# ------------------------------------------------------------------------------------------------
note "install the package for the service checks"
if [ -n "$DEB" ] && apt_install; then
	cp $T/apt.log $O/apt-install-2.log
	timing installed-again
	problems=""
	check_prop() {
		v=$(prop facekiosk.service "$1")
		[ "$v" = "$2" ] || problems="$problems $1=$v(want $2)"
	}
	check_prop Type notify
	check_prop User facekiosk
	check_prop Restart on-failure
	check_prop NoNewPrivileges yes
	check_prop ProtectSystem strict
	check_prop DevicePolicy closed
	check_prop UnitFileState enabled
	[ "$(prop facekiosk.service WatchdogUSec)" != 0 ] || problems="$problems WatchdogUSec=0"
	prop facekiosk.service DeviceAllow | grep -q usb_device || problems="$problems no-DeviceAllow-usb"
	id -nG facekiosk | tr ' ' '\n' > $T/groups
	for g in video plugdev gpio; do grep -qx $g $T/groups || problems="$problems not-in-group-$g"; done
	systemd-analyze verify /lib/systemd/system/facekiosk.service > $T/verify.txt 2>&1 ||
		problems="$problems verify:$(head -3 $T/verify.txt | tr '\n' ' ')"
	[ -f /etc/modprobe.d/facekiosk.conf ] || problems="$problems no-modprobe-blacklist"
	if [ -z "$problems" ]; then
		result unit PASS "Type=notify WatchdogUSec=$(prop facekiosk.service WatchdogUSec) User=facekiosk groups=$(tr '\n' ',' < $T/groups)"
	else
		result unit FAIL "$problems"
	fi
	installed=yes
else
	result unit FAIL "apt-get install ./deb failed: $(tail -3 $T/apt.log | tr '\n' ' ')"
	installed=no
fi

if [ "$gpio_ok" = yes ]; then
	# The service (started at install) holds the button lines: stop it while the user's access is checked.
	systemctl stop facekiosk.service
	node=/dev/$CHIP
	perm=$(stat -c '%G %a' $node)
	if [ "$perm" != "gpio 660" ]; then
		result gpio FAIL "$node is '$perm', want 'gpio 660' (udev rule)"
	elif ! v=$(setpriv --reuid=facekiosk --regid=facekiosk --init-groups gpioget $CHIP 0 2>&1) || [ "$v" != 1 ]; then
		result gpio FAIL "the service user cannot read $CHIP line 0 (got '$v', want 1 = pulled up)"
	else
		echo pull-down > $SIM/sim_gpio0/pull
		v0=$(setpriv --reuid=facekiosk --regid=facekiosk --init-groups gpioget $CHIP 0 2>&1)
		echo pull-up > $SIM/sim_gpio0/pull
		if [ "$v0" = 0 ]; then
			result gpio PASS "$CHIP owned by gpio 660; the service user reads line 0: released 1, pressed 0"
		else
			result gpio FAIL "pull-down on line 0 read '$v0', want 0"
		fi
	fi
fi

# ------------------------------------------------------------------------------------------------
note "USB/IP: the emulated Kinect on vhci-hcd"
attached=no
attach() {
	usbip attach -r 127.0.0.1 -b 1-1 > $T/attach.txt 2>&1 || return 1
	wait_for 20 test -e /sys/bus/usb/devices/1-1/idProduct || return 1
	udevadm settle -t 20
}
if ! modprobe vhci-hcd; then
	result usbip FAIL "modprobe vhci-hcd failed"
elif [ ! -x $SERVER ]; then
	result usbip FAIL "$SERVER missing from the share"
else
	if [ -f $H/demo-recording/INDEX.txt ]; then
		# A local copy: uncached 9p in TCG cannot feed 30 frame pairs a second.
		cp -r $H/demo-recording $T/demo-recording
		timing recording-copied
		REC=$T/demo-recording
		$SERVER --stats $STATS --recording $REC > $O/usbip-server.log 2>&1 &
	else
		$SERVER --stats $STATS > $O/usbip-server.log 2>&1 &
	fi
	SERVER_PID=$!
	wait_for 10 usbip list -r 127.0.0.1
	usbip list -r 127.0.0.1 > $T/list.txt 2>&1
	if ! attach; then
		result usbip FAIL "usbip attach failed: $(cat $T/attach.txt | tr '\n' ' ')"
	else
		attached=yes
		timing attached
		D=/sys/bus/usb/devices/1-1
		ids="$(cat $D/idVendor):$(cat $D/idProduct)"
		dev=/dev/bus/usb/$(printf %03d "$(cat $D/busnum)")/$(printf %03d "$(cat $D/devnum)")
		perm=$(stat -c '%G %a' $dev)
		pc=$(cat $D/power/control)
		lsusb > $O/lsusb.txt
		if [ "$ids" != 045e:02ae ]; then
			result usbip FAIL "device 1-1 is $ids"
		elif [ "$installed" = yes ] && [ "$perm" != "facekiosk 660" ]; then
			result usbip FAIL "$dev is '$perm', want 'facekiosk 660' (udev rule)"
		elif [ "$installed" = yes ] && [ "$pc" != on ]; then
			result usbip FAIL "power/control is '$pc', want 'on' (udev rule)"
		else
			result usbip PASS "$(grep 045e:02ae $O/lsusb.txt); $dev '$perm'; power/control=$pc"
		fi
		# The kernel's webcam driver must not hold the camera.
		drv=$(basename "$(readlink $D/1-1:1.0/driver 2>/dev/null)" 2>/dev/null)
		if [ "$drv" = gspca_kinect ]; then
			result gspca FAIL "gspca_kinect is bound to 1-1:1.0"
		elif lsmod | grep -q '^gspca_kinect'; then
			result gspca FAIL "gspca_kinect was loaded"
		else
			result gspca PASS "camera interface driver '${drv:-none}'; gspca_kinect not loaded (blacklist)"
		fi
	fi
fi

# ------------------------------------------------------------------------------------------------
note "the installed service streams from the emulated Kinect"
service_up=no
if ! have_daemon; then
	for c in stream buttons watchdog replug; do
		result $c SKIP "the package does not install /usr/sbin/facekioskd yet"
	done
elif [ "$attached" != yes ]; then
	for c in stream buttons watchdog replug; do result $c SKIP "no emulated Kinect attached"; done
else
	# FACEKIOSK_VM_AVATARS on the host (prepare.sh writes it to the share): the avatars to run the
	# service checks with, instead of the package's default configuration.
	if [ -s $H/avatar-names ]; then
		names=$(cat $H/avatar-names)
		sed -i "s/^names = .*/names = $names/" /etc/facekiosk/facekiosk.toml
		note "avatar.names = $names (FACEKIOSK_VM_AVATARS)"
	fi
	# The demo recording's depth is already aligned to colour (a synthetic recording, docs/configuration.md).
	if [ -n "$REC" ]; then
		sed -i "s/^depth_registered = false/depth_registered = true/" /etc/facekiosk/facekiosk.toml
		note "camera.depth_registered = true (the USB/IP Kinect serves the demo recording)"
	fi
	# It was started at install, before the camera was attached: restart for a clean baseline.
	systemctl restart facekiosk.service
	if ! wait_for $WATCHDOG_WAIT_S sh -c '[ "$(systemctl show -p ActiveState --value facekiosk.service)" = active ]'; then
		result stream FAIL "facekiosk.service is $(prop facekiosk.service ActiveState)/$(prop facekiosk.service SubState)"
	else
		timing service-active
		p0=$(stat_of iso_packets); sleep 5; p1=$(stat_of iso_packets)
		pid=$(prop facekiosk.service MainPID)
		usbfd=$(ls -l /proc/$pid/fd 2>/dev/null | grep -c /dev/bus/usb)
		if [ "${p1:-0}" -gt "${p0:-0}" ] && [ "$usbfd" -gt 0 ] &&
			wait_for 30 sh -c 'journalctl -b -u facekiosk.service -o cat | grep -q "Camera streaming"'; then
			result stream PASS "iso packets $p0 -> $p1 in 5 s; MainPID $pid holds $usbfd usbfs fd(s)"
			service_up=yes
		else
			result stream FAIL "iso packets $p0 -> $p1, usbfs fds $usbfd, journal: $(journalctl -b -u facekiosk.service -o cat | tail -3 | tr '\n' ' ')"
		fi
	fi
fi

if [ "$service_up" = yes ]; then
	note "a face: the service tracks the recording's visitor"
	if [ -z "$REC" ]; then
		result face SKIP "no demo recording in the share: the camera serves the emulator's test scene"
	elif wait_for 150 sh -c '[ "$(systemctl show -p StatusText --value facekiosk.service)" = tracking ]'; then
		timing tracking
		result face PASS "StatusText tracking: the demo recording's visitor is tracked through usbfs"
	else
		result face FAIL "StatusText '$(prop facekiosk.service StatusText)' 150 s after streaming; journal: $(journalctl -b -u facekiosk.service -o cat | tail -3 | tr '\n' ' ')"
	fi

	note "buttons through gpio-sim"
	if [ "$gpio_ok" != yes ]; then
		result buttons SKIP "no gpio-sim chip"
	else
		n0=$(journalctl -b -u facekiosk.service -o cat | grep -c 'Button next_person')
		echo pull-down > $SIM/sim_gpio0/pull; sleep 0.3; echo pull-up > $SIM/sim_gpio0/pull
		if wait_for 15 sh -c "[ \$(journalctl -b -u facekiosk.service -o cat | grep -c 'Button next_person') -gt $n0 ]"; then
			result buttons PASS "a press on FACEKIOSK_NEXT_PERSON reached the service"
		else
			result buttons FAIL "no 'Button next_person' in the journal after a press"
		fi
	fi

	note "screendump of the avatar"
	echo "FKVM-SCREENDUMP"
	if wait_for 60 test -e $H/screendump.done; then
		result screendump PASS "the host took the screendump while the service was active"
	else
		result screendump FAIL "the host did not answer the screendump request"
	fi

	note "a hung pipeline: SIGSTOP of the main PID, systemd's watchdog restarts the service"
	r0=$(prop facekiosk.service NRestarts); pid0=$(prop facekiosk.service MainPID)
	kill -STOP "$pid0"
	timing hung
	if wait_for $WATCHDOG_WAIT_S sh -c "[ \$(systemctl show -p NRestarts --value facekiosk.service) -gt $r0 ] &&
		[ \$(systemctl show -p ActiveState --value facekiosk.service) = active ]"; then
		timing restarted
		result watchdog PASS "NRestarts $r0 -> $(prop facekiosk.service NRestarts), MainPID $pid0 -> $(prop facekiosk.service MainPID); $(journalctl -b -u facekiosk.service -o cat | grep -m1 -i 'watchdog timeout')"
	else
		result watchdog FAIL "NRestarts $r0 -> $(prop facekiosk.service NRestarts), state $(prop facekiosk.service ActiveState)"
		hung_report "$pid0"
		pid1=$(prop facekiosk.service MainPID)
		[ -n "$pid1" ] && [ "$pid1" != 0 ] && [ "$pid1" != "$pid0" ] && hung_report "$pid1"
	fi

	note "unplug and replug: usbip detach, attach again"
	usbip detach -p 0 > $T/detach.txt 2>&1
	wait_for 20 sh -c '! test -e /sys/bus/usb/devices/1-1'
	if wait_for 30 sh -c 'journalctl -b -u facekiosk.service -o cat | grep -q "Camera lost"'; then lost=yes; else lost=no; fi
	sleep 2
	if ! attach; then
		result replug FAIL "re-attach failed: $(cat $T/attach.txt | tr '\n' ' ')"
	else
		p0=$(stat_of iso_packets)
		if wait_for 60 sh -c "[ \$(sed -n 's/^iso_packets=//p' $STATS) -gt $p0 ]" &&
			[ "$(prop facekiosk.service ActiveState)" = active ]; then
			result replug PASS "camera lost=$lost; streaming again after re-attach (iso packets beyond $p0), service active"
		else
			result replug FAIL "no iso packets after re-attach (camera lost=$lost), service $(prop facekiosk.service ActiveState)"
		fi
	fi
	timing replugged
fi
if [ "$service_up" != yes ]; then
	echo "FKVM-SCREENDUMP"
	wait_for 60 test -e $H/screendump.done
	result screendump SKIP "the service is not streaming: the picture shows the console, not the avatar"
fi

# ------------------------------------------------------------------------------------------------
note "the whole boot: failed units and systemd's cycle messages"
systemctl --failed --no-legend --no-pager --plain > $T/failed.txt
journalctl -b --no-pager > $O/journal.txt 2>&1
dmesg > $O/dmesg.txt
if [ -s $T/failed.txt ]; then
	result units FAIL "failed: $(awk '{print $1}' $T/failed.txt | tr '\n' ' ')"
elif grep -qi 'found ordering cycle' $O/journal.txt; then
	result units FAIL "$(grep -i -m1 'found ordering cycle' $O/journal.txt)"
else
	result units PASS "0 failed units, no ordering cycle in the journal"
fi
[ -n "$SERVER_PID" ] && kill $SERVER_PID 2>/dev/null
cp $STATS $O/usbip.stats 2>/dev/null
timing harness-end
exit 0
