#include "driver/conversions.h"

#include <cerrno>
#include <cstring>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

namespace facekiosk::driver {

namespace {

/* Generic MSB-first packer/unpacker: a bit accumulator, as in docs/protocol.md §4.1. */
template<unsigned Bits>
int unpackGeneric(std::span<const uint8_t> packed, std::span<uint16_t> out)
{
	if (packed.size() * 8 < out.size() * Bits)
		return -EINVAL;
	uint32_t acc = 0;
	unsigned have = 0;
	const uint8_t *src = packed.data();
	for (uint16_t &v : out) {
		while (have < Bits) {
			acc = (acc << 8) | *src++;
			have += 8;
		}
		have -= Bits;
		v = uint16_t((acc >> have) & ((1u << Bits) - 1));
	}
	return 0;
}

template<unsigned Bits>
int packGeneric(std::span<const uint16_t> values, std::span<uint8_t> packed)
{
	if (packed.size() * 8 < values.size() * Bits)
		return -EINVAL;
	uint32_t acc = 0;
	unsigned have = 0;
	uint8_t *dst = packed.data();
	for (uint16_t v : values) {
		acc = (acc << Bits) | (v & ((1u << Bits) - 1));
		have += Bits;
		while (have >= 8) {
			have -= 8;
			*dst++ = uint8_t(acc >> have);
		}
	}
	if (have)
		*dst = uint8_t(acc << (8 - have));
	return 0;
}

} /* namespace */

int unpackDepth11(std::span<const uint8_t> packed, std::span<uint16_t> out)
{
	if (out.size() % 8 || packed.size() < out.size() / 8 * 11)
		return -EINVAL;
	/*
	 * 8 pixels in 11 bytes (88 bits, MSB first), read as two overlapping big-endian 64-bit words:
	 * bytes 0-7 hold pixels 0-4, bytes 3-10 pixels 5-7. About 3 instructions per pixel instead of
	 * the 8-9 of the byte-wise shifts (callgrind), and no read past the 11 bytes.
	 */
	const uint8_t *r = packed.data();
	uint16_t *p = out.data();
	for (size_t n = out.size() / 8; n; n--, r += 11, p += 8) {
		uint64_t a, b;
		std::memcpy(&a, r, 8);
		std::memcpy(&b, r + 3, 8);
		a = __builtin_bswap64(a);
		b = __builtin_bswap64(b);
		p[0] = uint16_t(a >> 53);
		p[1] = uint16_t((a >> 42) & 0x7ff);
		p[2] = uint16_t((a >> 31) & 0x7ff);
		p[3] = uint16_t((a >> 20) & 0x7ff);
		p[4] = uint16_t((a >> 9) & 0x7ff);
		p[5] = uint16_t((b >> 22) & 0x7ff);
		p[6] = uint16_t((b >> 11) & 0x7ff);
		p[7] = uint16_t(b & 0x7ff);
	}
	return 0;
}

int unpackDepth10(std::span<const uint8_t> packed, std::span<uint16_t> out)
{
	if (out.size() % 4)
		return -EINVAL;
	return unpackGeneric<10>(packed, out);
}

int packDepth11(std::span<const uint16_t> values, std::span<uint8_t> packed)
{
	return packGeneric<11>(values, packed);
}

int packDepth10(std::span<const uint16_t> values, std::span<uint8_t> packed)
{
	return packGeneric<10>(values, packed);
}

namespace {

class SerialDemosaic : public cv::ParallelLoopBody
{
public:
	SerialDemosaic(const cv::Mat &src, cv::Mat &dst) : src_(src), dst_(dst) {}
	void operator()(const cv::Range &) const override { cv::cvtColor(src_, dst_, cv::COLOR_BayerGB2RGB); }

private:
	const cv::Mat &src_;
	cv::Mat &dst_;
};

bool validBayerSizes(size_t bayerBytes, size_t rgbBytes, int width, int height)
{
	if (width < 2 || height < 2 || width % 2 || height % 2)
		return false;
	const size_t pixels = size_t(width) * size_t(height);
	return bayerBytes >= pixels && rgbBytes >= pixels * 3;
}

} /* namespace */

int bayerGrbgToRgb(std::span<const uint8_t> bayer, std::span<uint8_t> rgb, int width, int height)
{
	if (!validBayerSizes(bayer.size(), rgb.size(), width, height))
		return -EINVAL;
	/* Headers over caller memory: cvtColor writes in place and allocates no image. OpenCV names a
	 * pattern by the second row's second and third pixels, so our G R / B G is its "GB". */
	const cv::Mat src(height, width, CV_8UC1, const_cast<uint8_t *>(bayer.data()));
	cv::Mat dst(height, width, CV_8UC3, rgb.data());
	/*
	 * On this thread only. cvtColor splits a 640x480 frame into 5 stripes for OpenCV's thread pool;
	 * waking the pool and its workers' spin-wait cost more CPU than the 0.15 ms job (VM, 2 vCPUs:
	 * a worker thread used 3x the consumer's CPU). OpenCV runs a parallel_for_ nested in another one
	 * serially, and a one-iteration parallel_for_ runs on the caller.
	 */
	const SerialDemosaic body(src, dst);
	cv::parallel_for_(cv::Range(0, 1), body);
	return 0;
}

int rgbToBayerGrbg(std::span<const uint8_t> rgb, std::span<uint8_t> bayer, int width, int height)
{
	if (!validBayerSizes(bayer.size(), rgb.size(), width, height))
		return -EINVAL;
	for (int y = 0; y < height; y++) {
		const uint8_t *s = rgb.data() + size_t(y) * width * 3;
		uint8_t *d = bayer.data() + size_t(y) * width;
		/* Channel of each site: even row G R, odd row B G. */
		const int even = y % 2 == 0 ? 1 : 2, odd = y % 2 == 0 ? 0 : 1;
		for (int x = 0; x < width; x += 2) {
			d[x] = s[3 * x + even];
			d[x + 1] = s[3 * (x + 1) + odd];
		}
	}
	return 0;
}

} /* namespace facekiosk::driver */
