/* The fallback kiosk display: the legacy framebuffer (/dev/fb0), 32 or 16 bits per pixel. */
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <linux/fb.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "appliance/display.h"
#include "appliance/log.h"
#include "appliance/scanout.h"

namespace facekiosk::appliance {

namespace {

class FbdevDisplay : public Display
{
public:
	explicit FbdevDisplay(int fd) : fd_(fd) {}
	~FbdevDisplay() override
	{
		if (map_)
			munmap(map_, size_);
		close(fd_);
	}

	std::string_view name() const override { return "fbdev"; }

	int configure(int width, int height) override
	{
		fb_var_screeninfo var{};
		fb_fix_screeninfo fix{};
		if (ioctl(fd_, FBIOGET_VSCREENINFO, &var) < 0 || ioctl(fd_, FBIOGET_FSCREENINFO, &fix) < 0) {
			int err = errno;
			log().error("display: fbdev screen info: {}", std::strerror(err));
			return -err;
		}
		if (var.bits_per_pixel != 32 && var.bits_per_pixel != 16) {
			log().error("display: fbdev with {} bits per pixel is not supported", var.bits_per_pixel);
			return -ENOTSUP;
		}
		Scanout::Format f;
		f.bytesPerPixel = static_cast<int>(var.bits_per_pixel / 8);
		f.redShift = static_cast<int>(var.red.offset);
		f.greenShift = static_cast<int>(var.green.offset);
		f.blueShift = static_cast<int>(var.blue.offset);
		f.redBits = static_cast<int>(var.red.length);
		f.greenBits = static_cast<int>(var.green.length);
		f.blueBits = static_cast<int>(var.blue.length);
		pitch_ = fix.line_length;
		size_ = fix.smem_len;
		void *p = mmap(nullptr, size_, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, 0);
		if (p == MAP_FAILED) {
			int err = errno;
			log().error("display: cannot mmap the framebuffer: {}", std::strerror(err));
			return -err;
		}
		map_ = static_cast<uint8_t *>(p);
		scanout_.configure(width, height, static_cast<int>(var.xres), static_cast<int>(var.yres), f);
		log().info("display: fbdev {}x{} {} bpp", var.xres, var.yres, var.bits_per_pixel);
		return 0;
	}

	int present(const RgbaView &frame) noexcept override
	{
		scanout_.blit(frame, map_, pitch_);
		return 0;
	}

private:
	int fd_;
	uint8_t *map_ = nullptr;
	size_t size_ = 0;
	uint32_t pitch_ = 0;
	Scanout scanout_;
};

} /* namespace */

std::unique_ptr<Display> createFbdevDisplay(const std::string &device)
{
	std::string path = device.empty() ? "/dev/fb0" : device;
	int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
	if (fd < 0) {
		if (!device.empty())
			log().warn("display: cannot open {}: {}", path, std::strerror(errno));
		return nullptr;
	}
	return std::make_unique<FbdevDisplay>(fd);
}

} /* namespace facekiosk::appliance */
