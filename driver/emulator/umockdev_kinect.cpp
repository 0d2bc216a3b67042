#include "driver/emulator/umockdev_kinect.h"

#include <algorithm>
#include <cerrno>
#include <condition_variable>
#include <cstddef>
#include <cstring>
#include <list>
#include <mutex>
#include <thread>
#include <unistd.h>
#include <vector>

#include <glib.h>
#include <sys/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include "driver/log.h"

namespace facekiosk::driver::emu {

namespace {

constexpr int kBus = 1;
constexpr int kHotplugPollMs = 5;
/* A paced endpoint more than this far behind real time restarts its schedule instead of bursting. */
constexpr gint64 kMaxPaceLagUs = 100000;
/* Longest a paced reap is held back: one 16-packet transfer is 2 ms. */
constexpr gint64 kMaxParkUs = 4000;
/* Reaps in a row before one EAGAIN: two rings' worth of transfers. */
constexpr int kMaxReapBurst = 32;

std::string hex(std::span<const uint8_t> bytes)
{
	static const char digits[] = "0123456789abcdef";
	std::string s;
	for (uint8_t b : bytes) {
		s += digits[b >> 4];
		s += digits[b & 15];
	}
	return s;
}

/* One URB the client submitted and has not reaped yet. */
struct Urb {
	UMockdevIoctlData *data; /* holds a reference */
	UMockdevIoctlClient *client;
	int forcedStatus = 0; /* -ENOENT after DISCARDURB, -ESHUTDOWN after unplug */
};

} /* namespace */

struct UmockdevKinect::Impl {
	struct Node {
		Impl *owner;
		Function function;
		int devnum;
		std::string devnode; /* /dev/bus/usb/001/00N */
		std::string syspath; /* /sys/devices/... as the testbed names it */
		UMockdevIoctlBase *handler = nullptr;
		bool present = true;
		std::list<Urb> urbs; /* submission order */
		/* A paced REAPURBNDELAY held back until its URB is due, so clients sleep instead of spinning. */
		UMockdevIoctlClient *parkedClient = nullptr;
		UMockdevIoctlData *parkedArg = nullptr;
		GSource *parkedTimer = nullptr;
		int reapBurst = 0; /* URBs reaped since the last EAGAIN */
		/*
		 * A control URB was reaped since the last EAGAIN: the next reap answers EAGAIN, so libusb's
		 * event loop returns to the caller waiting for that transfer. libusb 1.0.26 reaps up to 26
		 * URBs per call, and a paced reap is parked until an iso URB is due, so it never sees EAGAIN
		 * on its own while iso streams: a control transfer then took 25-80 ms, and a client that was
		 * never late (an idle machine) never reported hostIdle(), so paced streams never started.
		 */
		bool controlSinceIdle = false;
	};

	static gboolean onIoctl(UMockdevIoctlBase *, UMockdevIoctlClient *client, gpointer user)
	{
		Node *node = static_cast<Node *>(user);
		std::lock_guard<std::recursive_mutex> l(node->owner->lock);
		if (!node->owner->workerContext && g_main_current_source())
			node->owner->workerContext = g_source_get_context(g_main_current_source());
		return node->owner->handleIoctl(*node, client);
	}

	static void onClientVanished(UMockdevIoctlBase *, UMockdevIoctlClient *client, gpointer user)
	{
		/* The client closed the node or died: forget its URBs. */
		Node *node = static_cast<Node *>(user);
		std::lock_guard<std::recursive_mutex> l(node->owner->lock);
		if (node->parkedClient == client)
			clearParked(*node);
		node->urbs.remove_if([client](const Urb &u) {
			if (u.client != client)
				return false;
			g_object_unref(u.data);
			return true;
		});
	}

	static void clearParked(Node &node)
	{
		g_source_destroy(node.parkedTimer);
		g_source_unref(node.parkedTimer);
		g_object_unref(node.parkedArg);
		g_object_unref(node.parkedClient);
		node.parkedTimer = nullptr;
		node.parkedClient = nullptr;
		node.parkedArg = nullptr;
	}

	static gboolean onTimer(gpointer user)
	{
		auto *self = static_cast<Impl *>(user);
		std::lock_guard<std::recursive_mutex> l(self->lock);
		self->checkHotplug();
		return G_SOURCE_CONTINUE;
	}

	DeviceModel *model = nullptr;
	UmockdevOptions options;
	GMainContext *context = nullptr;
	UMockdevTestbed *testbed = nullptr;
	GSource *timer = nullptr;
	std::list<Node> nodes; /* stable addresses: signal handlers point into it */
	int nextDevnum = 2;
	Node *camera = nullptr, *motor = nullptr;
	UmockdevStats stats;
	gint64 dueUs[2] = {0, 0}; /* pacing per iso endpoint */
	/*
	 * umockdev 0.17 runs the ioctl handlers on its own worker thread, the hotplug timer runs on
	 * `context`, and tests call in from theirs: everything touching the model holds this. Recursive
	 * because sending a uevent can dispatch handlers.
	 */
	std::recursive_mutex lock;
	GMainContext *workerContext = nullptr; /* where the handlers run; parked reaps wake there */
	bool replugging = false;
	bool motorPending = false; /* replugged camera, motor due at motorDue */
	Clock::time_point motorDue;

	~Impl();
	bool addDevice(Function function);
	void unplugDevices();
	void checkHotplug();
	gboolean handleIoctl(Node &node, UMockdevIoctlClient *client);
	void submit(Node &node, UMockdevIoctlClient *client, UMockdevIoctlData *arg);
	bool reap(Node &node, UMockdevIoctlClient *client, UMockdevIoctlData *arg);
	bool due(const usbdevfs_urb *u);
	/*
	 * Answer a reap with EAGAIN: it ends libusb's reap loop, so the host's event handling returns to
	 * its caller. `empty`: nothing was reapable, so a vanished node answers ENODEV instead.
	 */
	void answerAgain(Node &node, UMockdevIoctlClient *client, bool empty)
	{
		node.reapBurst = 0;
		node.controlSinceIdle = false;
		if (node.function == Function::Camera && node.present)
			model->hostIdle();
		umockdev_ioctl_client_complete(client, -1, empty && !node.present ? ENODEV : EAGAIN);
	}
	bool park(Node &node, UMockdevIoctlClient *client, UMockdevIoctlData *arg);
	void unpark(Node &node);
	void complete(Node &node, Urb &urb);
};

namespace {

std::string sysfsText(const DeviceIdentity &id, Function function, int devnum)
{
	const char *port = function == Function::Camera ? "1-1" : "1-2";
	char head[1024];
	std::snprintf(head, sizeof(head),
		      "P: /devices/pci0000:00/0000:00:14.0/usb%d/%s\n"
		      "N: bus/usb/%03d/%03d\n"
		      "E: DEVNAME=/dev/bus/usb/%03d/%03d\n"
		      "E: DEVTYPE=usb_device\nE: DRIVER=usb\n"
		      "E: PRODUCT=%x/%x/%x\nE: TYPE=0/0/0\n"
		      "E: BUSNUM=%03d\nE: DEVNUM=%03d\nE: MAJOR=189\nE: MINOR=%d\nE: SUBSYSTEM=usb\n"
		      "A: busnum=%d\nA: devnum=%d\nA: speed=480\nA: version= 2.00\n"
		      "A: idVendor=%04x\nA: idProduct=%04x\nA: bcdDevice=%04x\n"
		      "A: bConfigurationValue=1\nA: bNumConfigurations=1\nA: bNumInterfaces= 1\n"
		      "A: bDeviceClass=00\nA: bDeviceSubClass=00\nA: bDeviceProtocol=00\nA: bMaxPacketSize0=64\n"
		      "A: bmAttributes=c0\nA: configuration=\nA: maxchild=0\nA: rx_lanes=1\nA: tx_lanes=1\n"
		      "A: dev=189:%d\n"
		      /* sysfs strings end in a newline; without it lsusb drops the last character */
		      "A: manufacturer=%s\\n\nA: product=%s\\n\n",
		      kBus, port, kBus, devnum, kBus, devnum, id.idVendor, id.idProduct, id.bcdDevice, kBus,
		      devnum, (kBus - 1) * 128 + devnum - 1, kBus, devnum, id.idVendor, id.idProduct,
		      id.bcdDevice, (kBus - 1) * 128 + devnum - 1, id.manufacturer, id.product);
	std::string text = head;
	if (id.serial)
		text += std::string("A: serial=") + id.serial + "\\n\n";
	std::vector<uint8_t> desc(id.deviceDescriptor.begin(), id.deviceDescriptor.end());
	desc.insert(desc.end(), id.configDescriptor.begin(), id.configDescriptor.end());
	text += "H: descriptors=" + hex(desc) + "\n";
	return text;
}

constexpr char kRootHub[] =
	"P: /devices/pci0000:00/0000:00:14.0/usb1\n"
	"N: bus/usb/001/001\n"
	"E: DEVNAME=/dev/bus/usb/001/001\nE: DEVTYPE=usb_device\nE: DRIVER=usb\n"
	"E: PRODUCT=1d6b/2/601\nE: BUSNUM=001\nE: DEVNUM=001\nE: MAJOR=189\nE: MINOR=0\nE: SUBSYSTEM=usb\n"
	"A: busnum=1\nA: devnum=1\nA: speed=480\nA: version= 2.00\nA: idVendor=1d6b\nA: idProduct=0002\n"
	"A: bcdDevice=0601\nA: bConfigurationValue=1\nA: bNumConfigurations=1\nA: bNumInterfaces= 1\nA: maxchild=2\n"
	"A: bDeviceClass=09\nA: bDeviceSubClass=00\nA: bDeviceProtocol=01\nA: rx_lanes=1\nA: tx_lanes=1\n"
	"A: manufacturer=Linux umockdev ehci_hcd\\n\nA: product=EHCI Host Controller\\n\nA: dev=189:0\n"
	"H: descriptors=12010002090001406b1d020001060302010109021900010100e0000904000001090000000705810304000c\n";

} /* namespace */

/* -------------------------------------------------------------------------------- devices */

bool UmockdevKinect::Impl::addDevice(Function function)
{
	GError *err = nullptr;
	const int devnum = nextDevnum++;
	Node &node = nodes.emplace_back();
	node.owner = this;
	node.function = function;
	node.devnum = devnum;
	char path[64];
	std::snprintf(path, sizeof(path), "/dev/bus/usb/%03d/%03d", kBus, devnum);
	node.devnode = path;
	std::snprintf(path, sizeof(path), "/sys/devices/pci0000:00/0000:00:14.0/usb%d/%s", kBus,
		      function == Function::Camera ? "1-1" : "1-2");
	node.syspath = path;
	node.handler = umockdev_ioctl_base_new();
	g_signal_connect(node.handler, "handle-ioctl", G_CALLBACK(onIoctl), &node);
	g_signal_connect(node.handler, "client-vanished", G_CALLBACK(onClientVanished), &node);
	/*
	 * The handler goes first: under the preload add_from_string() already sends the "add" uevent,
	 * and a client reacting to it must find the ioctl socket, or its ioctls hit a plain file.
	 */
	if (!umockdev_testbed_attach_ioctl(testbed, node.devnode.c_str(), node.handler, &err)) {
		log().error("emulator: umockdev attach ioctl {}: {}", node.devnode, err->message);
		g_error_free(err);
		return false;
	}
	std::string text = sysfsText(DeviceModel::identity(function), function, devnum);
	if (!umockdev_testbed_add_from_string(testbed, text.c_str(), &err)) {
		log().error("emulator: umockdev add device: {}", err->message);
		g_error_free(err);
		return false;
	}
	(function == Function::Camera ? camera : motor) = &node;
	return true;
}

void UmockdevKinect::Impl::unplugDevices()
{
	for (Node *node : {camera, motor}) {
		if (!node || !node->present)
			continue;
		/* Marked first: sending the uevent may dispatch our own handlers re-entrantly. */
		node->present = false;
		/* What the kernel does on disconnect: in-flight URBs complete with -ESHUTDOWN. */
		for (Urb &u : node->urbs)
			u.forcedStatus = -ESHUTDOWN;
		umockdev_testbed_uevent(testbed, node->syspath.c_str(), "remove");
		umockdev_testbed_remove_device(testbed, node->syspath.c_str());
	}
	stats.unplugs++;
	log().info("emulator: unplugged (camera and motor removed from the testbed)");
}

void UmockdevKinect::Impl::checkHotplug()
{
	if (!model->connected()) {
		if (camera && camera->present)
			unplugDevices();
		auto due = model->replugDue();
		if (due && Clock::now() >= *due && !replugging) {
			replugging = true;
			model->replug();
			const bool ok = addDevice(Function::Camera);
			motorDue = Clock::now() + std::chrono::milliseconds(options.motorReplugLagMs);
			motorPending = true;
			if (!ok)
				log().error("emulator: replug failed");
			dueUs[0] = dueUs[1] = 0;
			stats.replugs++;
			replugging = false;
			log().info("emulator: replugged as {}", camera ? camera->devnode : "?");
		}
	}
	if (motorPending && !model->connected())
		motorPending = false; /* unplugged again before the motor came back */
	if (motorPending && Clock::now() >= motorDue && !replugging) {
		motorPending = false;
		replugging = true;
		if (!addDevice(Function::Motor))
			log().error("emulator: replugging the motor failed");
		else if (options.motorReplugLagMs > 0)
			log().info("emulator: motor replugged as {}", motor->devnode);
		replugging = false;
	}
}

UmockdevKinect::Impl::~Impl()
{
	std::lock_guard<std::recursive_mutex> l(lock);
	if (timer) {
		g_source_destroy(timer);
		g_source_unref(timer);
	}
	for (Node &node : nodes) {
		unpark(node);
		for (Urb &u : node.urbs)
			g_object_unref(u.data);
		if (testbed && node.present)
			umockdev_testbed_detach_ioctl(testbed, node.devnode.c_str(), nullptr);
		if (node.handler)
			g_object_unref(node.handler);
	}
	if (testbed)
		g_object_unref(testbed);
}

/* -------------------------------------------------------------------------------- URBs */

bool UmockdevKinect::Impl::due(const usbdevfs_urb *u)
{
	if (u->type != USBDEVFS_URB_TYPE_ISO || !options.pace)
		return true;
	gint64 &next = dueUs[(u->endpoint & 0x0f) == 2 ? 0 : 1];
	const gint64 now = g_get_monotonic_time();
	if (next == 0 || now - next > kMaxPaceLagUs)
		next = now;
	if (now < next)
		return false;
	next += gint64(kMicroframeUs) * u->number_of_packets;
	return true;
}

void UmockdevKinect::Impl::complete(Node &node, Urb &urb)
{
	auto *u = reinterpret_cast<usbdevfs_urb *>(urb.data->data);
	auto *buf = static_cast<uint8_t *>(u->buffer); /* the handler's copy, after resolve() */
	u->error_count = 0;
	if (urb.forcedStatus) {
		u->status = urb.forcedStatus;
		u->actual_length = 0;
		if (u->type == USBDEVFS_URB_TYPE_ISO) {
			for (int i = 0; i < u->number_of_packets; i++) {
				u->iso_frame_desc[i].actual_length = 0;
				u->iso_frame_desc[i].status = urb.forcedStatus;
			}
		}
		return;
	}
	switch (u->type) {
	case USBDEVFS_URB_TYPE_CONTROL: {
		stats.controlUrbs++;
		if (u->buffer_length < 8) {
			u->status = -EINVAL;
			u->actual_length = 0;
			break;
		}
		SetupPacket s{buf[0], buf[1], readLe16(buf + 2), readLe16(buf + 4), readLe16(buf + 6)};
		const size_t room = std::min<size_t>(s.wLength, size_t(u->buffer_length - 8));
		int r = model->control(node.function, s, {buf + 8, room});
		u->status = r < 0 ? (r == -ENODEV ? -ESHUTDOWN : r) : 0;
		u->actual_length = r < 0 ? 0 : r;
		break;
	}
	case USBDEVFS_URB_TYPE_ISO: {
		stats.isoUrbs++;
		size_t offset = 0;
		int total = 0;
		for (int i = 0; i < u->number_of_packets; i++) {
			usbdevfs_iso_packet_desc &d = u->iso_frame_desc[i];
			int n = 0;
			if (offset + d.length <= size_t(u->buffer_length))
				n = model->isoPacket(u->endpoint, {buf + offset, d.length});
			d.actual_length = n > 0 ? unsigned(n) : 0;
			d.status = 0;
			total += int(d.actual_length);
			offset += d.length;
		}
		u->status = 0;
		u->actual_length = total;
		break;
	}
	default: /* the Kinect has no bulk or interrupt endpoints */
		u->status = -EPIPE;
		u->actual_length = 0;
		break;
	}
}

void UmockdevKinect::Impl::submit(Node &node, UMockdevIoctlClient *client, UMockdevIoctlData *arg)
{
	GError *err = nullptr;
	const gulong addr = *reinterpret_cast<gulong *>(arg->data);
	UMockdevIoctlData *ud = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), &err);
	if (!ud) {
		g_clear_error(&err);
		umockdev_ioctl_client_complete(client, -1, EFAULT);
		return;
	}
	auto *u = reinterpret_cast<usbdevfs_urb *>(ud->data);
	if (u->type == USBDEVFS_URB_TYPE_ISO && u->number_of_packets > 0) {
		/* iso_frame_desc[] trails the struct: drop the short copy and resolve the whole thing. */
		const gsize full = sizeof(usbdevfs_urb) + gsize(u->number_of_packets) * sizeof(usbdevfs_iso_packet_desc);
		umockdev_ioctl_data_reload(arg, &err);
		g_clear_error(&err);
		/*
		 * reload() forgets `arg`'s resolved children without unreferencing them (umockdev 0.17 to
		 * 0.19: a Vala resize(0) of the children array), so the short copy kept the reference arg
		 * held: one 56-byte URB copy and its object per iso submit, 0.3 MB/s at 30 fps. Drop that
		 * orphaned reference too, but only while it exists (a fixed umockdev leaves just ours).
		 */
		if (G_OBJECT(ud)->ref_count == 2)
			g_object_unref(ud);
		g_object_unref(ud); /* ours: resolve() returns a new reference (transfer full) */
		*reinterpret_cast<gulong *>(arg->data) = addr;
		ud = umockdev_ioctl_data_resolve(arg, 0, full, &err);
		if (!ud) {
			g_clear_error(&err);
			umockdev_ioctl_client_complete(client, -1, EFAULT);
			return;
		}
		u = reinterpret_cast<usbdevfs_urb *>(ud->data);
	}
	if (u->buffer_length > 0) {
		/* The URB (`ud`, its parent) keeps the buffer; the reference returned here is ours to drop. */
		UMockdevIoctlData *buffer =
			umockdev_ioctl_data_resolve(ud, offsetof(usbdevfs_urb, buffer), gsize(u->buffer_length), &err);
		if (!buffer) {
			g_clear_error(&err);
			g_object_unref(ud);
			umockdev_ioctl_client_complete(client, -1, EFAULT);
			return;
		}
		g_object_unref(buffer);
	}
	node.urbs.push_back({ud, client}); /* the queued URB owns resolve()'s reference */
	umockdev_ioctl_client_complete(client, 0, 0);
}

bool UmockdevKinect::Impl::park(Node &node, UMockdevIoctlClient *client, UMockdevIoctlData *arg)
{
	if (!options.pace || node.parkedClient)
		return false;
	gint64 soonest = 0;
	for (const Urb &u : node.urbs) {
		const auto *urb = reinterpret_cast<const usbdevfs_urb *>(u.data->data);
		if (u.client != client || urb->type != USBDEVFS_URB_TYPE_ISO)
			continue;
		const gint64 at = dueUs[(urb->endpoint & 0x0f) == 2 ? 0 : 1];
		soonest = soonest ? std::min(soonest, at) : at;
	}
	const gint64 now = g_get_monotonic_time();
	if (!soonest || soonest - now > kMaxParkUs)
		return false;
	node.parkedClient = UMOCKDEV_IOCTL_CLIENT(g_object_ref(client));
	node.parkedArg = UMOCKDEV_IOCTL_DATA(g_object_ref(arg));
	node.parkedTimer = g_timeout_source_new(0);
	g_source_set_ready_time(node.parkedTimer, std::max(soonest, now));
	g_source_set_callback(
		node.parkedTimer,
		[](gpointer user) -> gboolean {
			Node *n = static_cast<Node *>(user);
			std::lock_guard<std::recursive_mutex> l(n->owner->lock);
			n->owner->unpark(*n);
			return G_SOURCE_REMOVE;
		},
		&node, nullptr);
	g_source_attach(node.parkedTimer, workerContext ? workerContext : context);
	return true;
}

void UmockdevKinect::Impl::unpark(Node &node)
{
	if (!node.parkedClient)
		return;
	auto *client = UMOCKDEV_IOCTL_CLIENT(g_object_ref(node.parkedClient));
	auto *arg = UMOCKDEV_IOCTL_DATA(g_object_ref(node.parkedArg));
	clearParked(node);
	if (!reap(node, client, arg))
		answerAgain(node, client, true);
	g_object_unref(arg);
	g_object_unref(client);
}

bool UmockdevKinect::Impl::reap(Node &node, UMockdevIoctlClient *client, UMockdevIoctlData *arg)
{
	/*
	 * Control URBs and cancelled/shut-down ones first: EP0 completes independently of the iso
	 * schedule, as on a real controller. In submission order they waited behind both 16-URB rings,
	 * each of which was due again by the time it was reaped (30-80 ms per control transfer).
	 */
	auto pick = std::find_if(node.urbs.begin(), node.urbs.end(), [client](const Urb &u) {
		return u.client == client &&
		       (u.forcedStatus || reinterpret_cast<const usbdevfs_urb *>(u.data->data)->type != USBDEVFS_URB_TYPE_ISO);
	});
	for (auto it = node.urbs.begin(); pick == node.urbs.end() && it != node.urbs.end(); ++it) {
		if (it->client == client && due(reinterpret_cast<usbdevfs_urb *>(it->data->data)))
			pick = it;
	}
	if (pick == node.urbs.end())
		return false;
	Urb urb = *pick;
	node.urbs.erase(pick);
	complete(node, urb);
	if (reinterpret_cast<const usbdevfs_urb *>(urb.data->data)->type == USBDEVFS_URB_TYPE_CONTROL)
		node.controlSinceIdle = true;
	GError *err = nullptr;
	UMockdevIoctlData *out = umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), &err);
	g_clear_error(&err);
	if (out)
		umockdev_ioctl_data_set_ptr(out, 0, urb.data);
	umockdev_ioctl_client_complete(client, out ? 0 : -1, out ? 0 : EFAULT);
	g_object_unref(urb.data); /* `out` keeps it alive until written back */
	if (out)
		g_object_unref(out); /* complete() wrote it back; resolve() returned a new reference */
	if (!model->connected())
		checkHotplug();
	return true;
}

gboolean UmockdevKinect::Impl::handleIoctl(Node &node, UMockdevIoctlClient *client)
{
	GError *err = nullptr;
	const gulong req = umockdev_ioctl_client_get_request(client);
	UMockdevIoctlData *arg = umockdev_ioctl_client_get_arg(client);

	if (req == USBDEVFS_REAPURB || req == USBDEVFS_REAPURBNDELAY) {
		/*
		 * libusb reaps until EAGAIN (at most 26 URBs per call), and a client resubmits from its
		 * callback, so without a break its event loop would not return to the caller: after a
		 * control URB (see controlSinceIdle), and after a burst (an unpaced client).
		 */
		if (node.reapBurst >= kMaxReapBurst || node.controlSinceIdle) {
			answerAgain(node, client, false);
			return TRUE;
		}
		if (reap(node, client, arg)) {
			node.reapBurst++;
			return TRUE;
		}
		if (node.present && park(node, client, arg)) {
			node.reapBurst = 0;
			return TRUE;
		}
		answerAgain(node, client, true);
		return TRUE;
	}
	if (!node.present) {
		umockdev_ioctl_client_complete(client, -1, ENODEV);
		return TRUE;
	}
	switch (req) {
	case USBDEVFS_GET_CAPABILITIES: {
		UMockdevIoctlData *d = umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), &err);
		g_clear_error(&err);
		if (d)
			*reinterpret_cast<guint32 *>(d->data) = USBDEVFS_CAP_BULK_CONTINUATION |
								 USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
								 USBDEVFS_CAP_REAP_AFTER_DISCONNECT;
		umockdev_ioctl_client_complete(client, d ? 0 : -1, d ? 0 : EFAULT);
		return TRUE;
	}
	case USBDEVFS_CONNECTINFO: {
		UMockdevIoctlData *d = umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_connectinfo), &err);
		g_clear_error(&err);
		if (d) {
			auto *ci = reinterpret_cast<usbdevfs_connectinfo *>(d->data);
			ci->devnum = unsigned(node.devnum);
			ci->slow = 0;
		}
		umockdev_ioctl_client_complete(client, d ? 0 : -1, d ? 0 : EFAULT);
		return TRUE;
	}
	case USBDEVFS_GET_SPEED:
		umockdev_ioctl_client_complete(client, 3 /* USB_SPEED_HIGH */, 0);
		return TRUE;
	case USBDEVFS_CLAIMINTERFACE:
	case USBDEVFS_RELEASEINTERFACE:
	case USBDEVFS_SETINTERFACE:
	case USBDEVFS_SETCONFIGURATION:
	case USBDEVFS_CLEAR_HALT:
	case USBDEVFS_RESET:
	case USBDEVFS_RESETEP:
	case USBDEVFS_DISCONNECT_CLAIM:
		umockdev_ioctl_client_complete(client, 0, 0);
		return TRUE;
	case USBDEVFS_GETDRIVER:
	case USBDEVFS_IOCTL:
		/* No kernel driver is bound: libusb_kernel_driver_active() gives 0. */
		umockdev_ioctl_client_complete(client, -1, ENODATA);
		return TRUE;
	case USBDEVFS_SUBMITURB:
		submit(node, client, arg);
		return TRUE;
	case USBDEVFS_DISCARDURB: {
		const gulong addr = *reinterpret_cast<gulong *>(arg->data);
		for (auto it = node.urbs.begin(); it != node.urbs.end(); ++it) {
			if (it->client != client || it->data->client_addr != addr || it->forcedStatus)
				continue;
			it->forcedStatus = -ENOENT;
			/* The kernel gives a cancelled URB back at once, ahead of the others. */
			node.urbs.splice(node.urbs.begin(), node.urbs, it);
			stats.discardedUrbs++;
			umockdev_ioctl_client_complete(client, 0, 0);
			return TRUE;
		}
		umockdev_ioctl_client_complete(client, -1, EINVAL);
		return TRUE;
	}
	default:
		umockdev_ioctl_client_complete(client, -1, ENOTTY);
		return TRUE;
	}
}

/* -------------------------------------------------------------------------------- public */

std::unique_ptr<UmockdevKinect> UmockdevKinect::create(DeviceModel &model, UmockdevOptions options,
						       GMainContext *context)
{
	std::unique_ptr<UmockdevKinect> kinect(new UmockdevKinect());
	kinect->impl_ = std::make_unique<Impl>();
	Impl &d = *kinect->impl_;
	d.model = &model;
	d.options = options;
	model.setHostIdleGate(true);
	model.setAlignStreamStarts(options.pace);
	d.context = context;
	/* umockdev attaches the ioctl sockets to the thread-default context. */
	g_main_context_push_thread_default(context);
	d.testbed = umockdev_testbed_new();
	GError *err = nullptr;
	bool ok = umockdev_testbed_add_from_string(d.testbed, kRootHub, &err);
	if (!ok) {
		log().error("emulator: umockdev root hub: {}", err->message);
		g_error_free(err);
	}
	ok = ok && d.addDevice(Function::Camera) && d.addDevice(Function::Motor);
	g_main_context_pop_thread_default(context);
	if (!ok)
		return nullptr;
	d.timer = g_timeout_source_new(kHotplugPollMs);
	g_source_set_callback(d.timer, Impl::onTimer, &d, nullptr);
	g_source_attach(d.timer, context);
	return kinect;
}

UmockdevKinect::~UmockdevKinect() = default;

std::string UmockdevKinect::rootDir() const
{
	gchar *root = umockdev_testbed_get_root_dir(impl_->testbed);
	std::string s = root ? root : "";
	g_free(root);
	return s;
}

std::string UmockdevKinect::cameraNode() const
{
	return impl_->camera ? impl_->camera->devnode : std::string();
}

const UmockdevStats &UmockdevKinect::stats() const
{
	return impl_->stats;
}

void UmockdevKinect::withLock(const std::function<void()> &fn) const
{
	std::lock_guard<std::recursive_mutex> l(impl_->lock);
	fn();
}

std::string umockdevPreloadPath()
{
	const std::string path = std::string(FACEKIOSK_UMOCKDEV_LIBDIR) + "/libumockdev-preload.so.0";
	return ::access(path.c_str(), R_OK) == 0 ? path : std::string();
}

/* -------------------------------------------------------------------------------- thread */

struct EmulatorThread::Impl {
	GMainContext *context = nullptr;
	GMainLoop *loop = nullptr;
	std::thread thread;
	std::unique_ptr<DeviceModel> model;
	std::unique_ptr<UmockdevKinect> kinect;

	/* Runs `fn` on the emulator thread and waits for it. */
	void run(const std::function<void()> &fn);
};

std::unique_ptr<EmulatorThread> EmulatorThread::create(std::unique_ptr<FrameSource> source,
						       DeviceOptions device, UmockdevOptions transport)
{
	std::unique_ptr<EmulatorThread> t(new EmulatorThread());
	t->impl_ = std::make_unique<Impl>();
	Impl &d = *t->impl_;
	d.model = DeviceModel::create(std::move(source), std::move(device));
	if (!d.model)
		return nullptr;
	d.context = g_main_context_new();
	d.loop = g_main_loop_new(d.context, FALSE);
	/* The testbed is built here, before the thread iterates the context: nothing is dispatched yet. */
	d.kinect = UmockdevKinect::create(*d.model, transport, d.context);
	if (!d.kinect) {
		g_main_loop_unref(d.loop);
		g_main_context_unref(d.context);
		d.loop = nullptr;
		d.context = nullptr;
		return nullptr;
	}
	d.thread = std::thread([&d] {
		g_main_context_push_thread_default(d.context);
		g_main_loop_run(d.loop);
		g_main_context_pop_thread_default(d.context);
	});
	return t;
}

EmulatorThread::~EmulatorThread()
{
	if (!impl_ || !impl_->loop)
		return;
	/* The testbed and handlers belong to the emulator thread: tear them down there. */
	impl_->run([this] { impl_->kinect.reset(); });
	g_main_loop_quit(impl_->loop);
	impl_->thread.join();
	g_main_loop_unref(impl_->loop);
	g_main_context_unref(impl_->context);
}

void EmulatorThread::invoke(const std::function<void(DeviceModel &, const UmockdevKinect &)> &fn)
{
	impl_->kinect->withLock([&] { fn(*impl_->model, *impl_->kinect); });
}

void EmulatorThread::Impl::run(const std::function<void()> &fn)
{
	struct Call {
		const std::function<void()> *fn;
		std::mutex lock;
		std::condition_variable cv;
		bool done = false;
	} call{&fn};
	g_main_context_invoke(
		context,
		[](gpointer user) -> gboolean {
			auto *c = static_cast<Call *>(user);
			(*c->fn)();
			std::lock_guard<std::mutex> l(c->lock);
			c->done = true;
			c->cv.notify_one();
			return G_SOURCE_REMOVE;
		},
		&call);
	std::unique_lock<std::mutex> l(call.lock);
	call.cv.wait(l, [&] { return call.done; });
}

} /* namespace facekiosk::driver::emu */
