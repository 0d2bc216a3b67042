/*
 * The kiosk display: DRM/KMS dumb buffers, full screen on the first connected connector, two buffers
 * flipped on vsync. fbdev (display_fbdev.cpp) is the fallback where dumb buffers are unsupported.
 */
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>
#include <xf86drm.h>
#include <xf86drmMode.h>

#include "appliance/display.h"
#include "appliance/log.h"
#include "appliance/scanout.h"

namespace facekiosk::appliance {

namespace {

struct DumbBuffer {
	uint32_t handle = 0, fbId = 0, pitch = 0;
	uint64_t size = 0;
	uint8_t *map = nullptr;
};

class DrmDisplay : public Display
{
public:
	explicit DrmDisplay(int fd) : fd_(fd) {}

	~DrmDisplay() override
	{
		if (savedCrtc_) {
			/* Give the console its picture back. */
			(void)drmModeSetCrtc(fd_, savedCrtc_->crtc_id, savedCrtc_->buffer_id, savedCrtc_->x, savedCrtc_->y,
					     &connectorId_, 1, &savedCrtc_->mode);
			drmModeFreeCrtc(savedCrtc_);
		}
		for (DumbBuffer &b : buffers_) {
			if (b.map)
				munmap(b.map, b.size);
			if (b.fbId)
				drmModeRmFB(fd_, b.fbId);
			if (b.handle) {
				drm_mode_destroy_dumb d{};
				d.handle = b.handle;
				(void)drmIoctl(fd_, DRM_IOCTL_MODE_DESTROY_DUMB, &d);
			}
		}
		close(fd_);
	}

	std::string_view name() const override { return "drm"; }

	int configure(int width, int height) override
	{
		drmModeRes *res = drmModeGetResources(fd_);
		if (!res) {
			log().error("display: drmModeGetResources failed: {}", std::strerror(errno));
			return -ENODEV;
		}
		int ret = -ENODEV;
		for (int i = 0; i < res->count_connectors && ret < 0; ++i) {
			drmModeConnector *conn = drmModeGetConnector(fd_, res->connectors[i]);
			if (!conn)
				continue;
			if (conn->connection == DRM_MODE_CONNECTED && conn->count_modes > 0)
				ret = useConnector(res, conn);
			drmModeFreeConnector(conn);
		}
		drmModeFreeResources(res);
		if (ret < 0) {
			log().error("display: no connected DRM connector with a usable mode");
			return ret;
		}
		for (DumbBuffer &b : buffers_) {
			ret = createBuffer(&b);
			if (ret < 0)
				return ret;
		}
		scanout_.configure(width, height, mode_.hdisplay, mode_.vdisplay, Scanout::Format{});
		savedCrtc_ = drmModeGetCrtc(fd_, crtcId_);
		if (drmModeSetCrtc(fd_, crtcId_, buffers_[0].fbId, 0, 0, &connectorId_, 1, &mode_) < 0) {
			int err = errno;
			log().error("display: cannot set the DRM mode {}x{} (is another program the DRM master?): {}",
				    mode_.hdisplay, mode_.vdisplay, std::strerror(err));
			return -err;
		}
		log().info("display: DRM/KMS {}x{}@{}", mode_.hdisplay, mode_.vdisplay, mode_.vrefresh);
		return 0;
	}

	int present(const RgbaView &frame) noexcept override
	{
		DumbBuffer &b = buffers_[back_];
		scanout_.blit(frame, b.map, b.pitch);
		if (drmModePageFlip(fd_, crtcId_, b.fbId, DRM_MODE_PAGE_FLIP_EVENT, this) < 0) {
			/* Some drivers refuse flips: a plain mode set still shows the frame (may tear). */
			if (drmModeSetCrtc(fd_, crtcId_, b.fbId, 0, 0, &connectorId_, 1, &mode_) < 0)
				return -errno;
		} else {
			waitFlip();
		}
		back_ ^= 1;
		return 0;
	}

private:
	int useConnector(drmModeRes *res, drmModeConnector *conn)
	{
		mode_ = conn->modes[0];
		for (int m = 0; m < conn->count_modes; ++m) {
			if (conn->modes[m].type & DRM_MODE_TYPE_PREFERRED) {
				mode_ = conn->modes[m];
				break;
			}
		}
		for (int e = 0; e < conn->count_encoders; ++e) {
			drmModeEncoder *enc = drmModeGetEncoder(fd_, conn->encoders[e]);
			if (!enc)
				continue;
			uint32_t crtc = enc->crtc_id;
			for (int c = 0; !crtc && c < res->count_crtcs; ++c) {
				if (enc->possible_crtcs & (1u << c))
					crtc = res->crtcs[c];
			}
			drmModeFreeEncoder(enc);
			if (crtc) {
				crtcId_ = crtc;
				connectorId_ = conn->connector_id;
				return 0;
			}
		}
		return -ENODEV;
	}

	int createBuffer(DumbBuffer *b)
	{
		drm_mode_create_dumb create{};
		create.width = mode_.hdisplay;
		create.height = mode_.vdisplay;
		create.bpp = 32;
		if (drmIoctl(fd_, DRM_IOCTL_MODE_CREATE_DUMB, &create) < 0)
			return fail("cannot create a dumb buffer");
		b->handle = create.handle;
		b->pitch = create.pitch;
		b->size = create.size;
		if (drmModeAddFB(fd_, mode_.hdisplay, mode_.vdisplay, 24, 32, b->pitch, b->handle, &b->fbId) < 0)
			return fail("cannot add a framebuffer");
		drm_mode_map_dumb map{};
		map.handle = b->handle;
		if (drmIoctl(fd_, DRM_IOCTL_MODE_MAP_DUMB, &map) < 0)
			return fail("cannot map a dumb buffer");
		void *p = mmap(nullptr, b->size, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, map.offset);
		if (p == MAP_FAILED)
			return fail("cannot mmap a dumb buffer");
		b->map = static_cast<uint8_t *>(p);
		std::memset(b->map, 0, b->size);
		return 0;
	}

	int fail(const char *what)
	{
		int err = errno;
		log().error("display: {}: {}", what, std::strerror(err));
		return -err;
	}

	void waitFlip()
	{
		drmEventContext ctx{};
		ctx.version = 2;
		ctx.page_flip_handler = [](int, unsigned, unsigned, unsigned, void *) {};
		pollfd pfd{fd_, POLLIN, 0};
		/* At most two refresh periods: a lost event must not stall the present thread. */
		if (poll(&pfd, 1, 100) > 0)
			(void)drmHandleEvent(fd_, &ctx);
	}

	int fd_;
	uint32_t crtcId_ = 0;
	uint32_t connectorId_ = 0;
	drmModeModeInfo mode_{};
	drmModeCrtc *savedCrtc_ = nullptr;
	DumbBuffer buffers_[2];
	int back_ = 1;
	Scanout scanout_;
};

} /* namespace */

std::unique_ptr<Display> createDrmDisplay(const std::string &device)
{
	std::string path = device;
	if (path.empty()) {
		for (int i = 0; i < 8 && path.empty(); ++i) {
			std::string p = "/dev/dri/card" + std::to_string(i);
			if (std::filesystem::exists(p))
				path = p;
		}
		if (path.empty())
			return nullptr; /* no DRM device: the caller falls back quietly */
	}
	int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
	if (fd < 0) {
		log().warn("display: cannot open {}: {}", path, std::strerror(errno));
		return nullptr;
	}
	uint64_t dumb = 0;
	if (drmGetCap(fd, DRM_CAP_DUMB_BUFFER, &dumb) < 0 || !dumb) {
		log().warn("display: {} has no dumb buffers", path);
		close(fd);
		return nullptr;
	}
	return std::make_unique<DrmDisplay>(fd);
}

} /* namespace facekiosk::appliance */
