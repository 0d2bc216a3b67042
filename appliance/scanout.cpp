#include "appliance/scanout.h"

#include <cstring>

namespace facekiosk::appliance {

void Scanout::configure(int srcWidth, int srcHeight, int dstWidth, int dstHeight, Format format)
{
	format_ = format;
	dstWidth_ = dstWidth;
	dstHeight_ = dstHeight;
	/* The largest scale that fits both ways; the rest is black bars. */
	double scale = std::min(double(dstWidth) / srcWidth, double(dstHeight) / srcHeight);
	int w = static_cast<int>(srcWidth * scale), h = static_cast<int>(srcHeight * scale);
	int x0 = (dstWidth - w) / 2, y0 = (dstHeight - h) / 2;
	srcX_.assign(dstWidth, -1);
	srcY_.assign(dstHeight, -1);
	for (int x = 0; x < w; ++x)
		srcX_[x0 + x] = std::min(srcWidth - 1, static_cast<int>(x / scale));
	for (int y = 0; y < h; ++y)
		srcY_[y0 + y] = std::min(srcHeight - 1, static_cast<int>(y / scale));
}

void Scanout::blit(const RgbaView &frame, uint8_t *dst, uint32_t pitch) const
{
	const Format &f = format_;
	for (int y = 0; y < dstHeight_; ++y) {
		uint8_t *row = dst + static_cast<size_t>(y) * pitch;
		if (srcY_[y] < 0) {
			std::memset(row, 0, static_cast<size_t>(dstWidth_) * f.bytesPerPixel);
			continue;
		}
		const uint8_t *src = frame.rgba.data() + static_cast<size_t>(srcY_[y]) * frame.width * 4;
		for (int x = 0; x < dstWidth_; ++x) {
			uint32_t px = 0;
			if (srcX_[x] >= 0) {
				const uint8_t *s = src + srcX_[x] * 4;
				px = (uint32_t(s[0] >> (8 - f.redBits)) << f.redShift) |
				     (uint32_t(s[1] >> (8 - f.greenBits)) << f.greenShift) |
				     (uint32_t(s[2] >> (8 - f.blueBits)) << f.blueShift);
			}
			if (f.bytesPerPixel == 4)
				std::memcpy(row + x * 4, &px, 4);
			else {
				uint16_t p16 = static_cast<uint16_t>(px);
				std::memcpy(row + x * 2, &p16, 2);
			}
		}
	}
}

} /* namespace facekiosk::appliance */
