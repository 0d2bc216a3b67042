#pragma once

#include <cstdint>
#include <vector>

#include "appliance/display.h"

namespace facekiosk::appliance {

/**
 * \brief Scaling of a rendered frame onto a scan-out buffer (DRM dumb buffer, fbdev), nearest neighbour,
 * aspect kept (letterboxed). The maps are computed once in configure(); blit() allocates nothing.
 */
class Scanout
{
public:
	struct Format {
		int bytesPerPixel = 4;                /* 4 (XRGB8888 style) or 2 (RGB565 style) */
		int redShift = 16, greenShift = 8, blueShift = 0;
		int redBits = 8, greenBits = 8, blueBits = 8;
	};

	void configure(int srcWidth, int srcHeight, int dstWidth, int dstHeight, Format format);
	/** \brief Write `frame` into `dst` (`pitch` bytes per row). The letterbox bars are written black. */
	void blit(const RgbaView &frame, uint8_t *dst, uint32_t pitch) const;

private:
	Format format_;
	int dstWidth_ = 0, dstHeight_ = 0;
	std::vector<int> srcX_; /* per destination column, -1 outside the picture */
	std::vector<int> srcY_; /* per destination row, -1 outside the picture */
};

} /* namespace facekiosk::appliance */
