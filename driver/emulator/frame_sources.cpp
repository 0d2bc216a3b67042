#include <algorithm>
#include <cmath>
#include <vector>

#include "driver/emulator/device_model.h"
#include "driver/log.h"
#include "driver/recording/fakenect.h"

namespace facekiosk::driver::emu {

namespace {

/* Appends `bits`-wide values MSB-first, flushing whole bytes MSB-first (libfreenect's packing). */
void packBits(std::span<const uint16_t> values, int bits, std::span<uint8_t> out)
{
	const uint32_t mask = (1u << bits) - 1;
	uint32_t acc = 0;
	int accBits = 0;
	size_t o = 0;
	for (uint16_t v : values) {
		acc = (acc << bits) | (v & mask);
		accBits += bits;
		while (accBits >= 8) {
			accBits -= 8;
			out[o++] = uint8_t(acc >> accBits);
		}
		acc &= (1u << accBits) - 1;
	}
}

/* ---------------------------------------------------------------------------- synthetic */

/*
 * A visitor at ~0.9 m in front of a wall at 2.5 m: an ellipsoid head over a wider shoulder blob,
 * swaying slowly left and right (period ~4 s), with a matching colour image (skin, shirt, wall).
 */
class SyntheticSource : public FrameSource
{
public:
	SyntheticSource() : calibration_(defaultCalibration())
	{
		for (int mm = 0; mm < int(mmToRaw_.size()); mm++)
			mmToRaw_[size_t(mm)] = rawFromMm(mm, calibration_);
	}

	std::optional<uint32_t> nextDepth(std::span<uint16_t> depth11) override
	{
		const Scene s = scene(depthFrame_);
		for (int y = 0; y < kFrameHeight; y++) {
			for (int x = 0; x < kFrameWidth; x++) {
				double mm = s.depthMm(x, y);
				depth11[size_t(y) * kFrameWidth + size_t(x)] =
					mm <= 0 ? kDepthRawNoValue : mmToRaw_[size_t(std::min(mm, 9999.0))];
			}
		}
		return kTimestamp0 + uint32_t(depthFrame_++) * kTicksPerFrame30;
	}

	std::optional<uint32_t> nextRgb(std::span<uint8_t> rgb) override
	{
		const Scene s = scene(rgbFrame_);
		for (int y = 0; y < kFrameHeight; y++) {
			for (int x = 0; x < kFrameWidth; x++) {
				uint8_t *p = &rgb[(size_t(y) * kFrameWidth + size_t(x)) * 3];
				double mm = s.depthMm(x, y);
				if (mm > 0 && mm < 1000 && y < s.neckY) { /* skin, slightly shaded off-centre */
					double shade = 1.0 - 0.3 * std::min(1.0, std::abs(x - s.headX) / s.headRx);
					p[0] = uint8_t(224 * shade);
					p[1] = uint8_t(172 * shade);
					p[2] = uint8_t(140 * shade);
				} else if (mm > 0 && mm < 1500) { /* shirt */
					p[0] = 40;
					p[1] = 70;
					p[2] = 150;
				} else { /* wall with a gentle gradient */
					p[0] = uint8_t(150 + y / 16);
					p[1] = uint8_t(150 + x / 32);
					p[2] = 140;
				}
			}
		}
		/* Colour frames come a fraction of a millisecond after depth, as on the device. */
		return kTimestamp0 + uint32_t(rgbFrame_++) * kTicksPerFrame30 + kColorOffsetTicks;
	}

	Calibration calibration() const override { return calibration_; }

private:
	static constexpr uint32_t kTimestamp0 = 0x10000000;
	static constexpr uint32_t kColorOffsetTicks = 30000; /* 0.5 ms */

	struct Scene {
		double headX, headY, headRx, headRy, headMm;
		double neckY;
		double depthMm(int x, int y) const
		{
			double dx = (x - headX) / headRx, dy = (y - headY) / headRy;
			double r2 = dx * dx + dy * dy;
			if (r2 < 1.0) /* ellipsoid: nose nearest, 60 mm deep at the rim */
				return headMm - 60.0 * std::sqrt(1.0 - r2);
			/* Shoulders: a wide ellipse below the head, 100 mm behind it. */
			double sx = (x - headX) / (headRx * 2.6), sy = (y - (neckY + headRy * 1.3)) / (headRy * 1.2);
			if (y > neckY && sx * sx + sy * sy < 1.0)
				return headMm + 100.0;
			if (y > 460 && (x < 8 || x > 600))
				return 0; /* a shadow band at the border, as the IR projector leaves */
			return 2500.0;
		}
	};

	static Scene scene(uint64_t frame)
	{
		const double t = double(frame) / 30.0;
		Scene s{};
		s.headX = 320 + 60 * std::sin(t * 1.6);
		s.headY = 190 + 6 * std::sin(t * 0.7);
		s.headRx = 62;
		s.headRy = 84;
		s.headMm = 900 + 40 * std::sin(t * 0.5);
		s.neckY = s.headY + s.headRy * 0.9;
		return s;
	}

	Calibration calibration_;
	std::array<uint16_t, 10000> mmToRaw_{};
	uint64_t depthFrame_ = 0;
	uint64_t rgbFrame_ = 0;
};

/* ---------------------------------------------------------------------------- recording */

class RecordingSource : public FrameSource
{
public:
	RecordingSource(std::unique_ptr<FakenectReader> reader, Calibration calibration, bool loop)
		: reader_(std::move(reader)), calibration_(calibration), loop_(loop)
	{
		for (const RecordingEntry &e : reader_->entries()) {
			if (e.type == SampleType::Depth)
				depth_.push_back(&e);
			else if (e.type == SampleType::Rgb)
				rgb_.push_back(&e);
		}
	}

	bool empty() const { return depth_.empty() && rgb_.empty(); }

	std::optional<uint32_t> nextDepth(std::span<uint16_t> depth11) override
	{
		const RecordingEntry *e = next(depth_, depthPos_);
		if (!e || reader_->readDepth(*e, depth11) < 0)
			return std::nullopt;
		return e->timestamp60MHz;
	}

	std::optional<uint32_t> nextRgb(std::span<uint8_t> rgb) override
	{
		const RecordingEntry *e = next(rgb_, rgbPos_);
		if (!e || reader_->readRgb(*e, rgb) < 0)
			return std::nullopt;
		return e->timestamp60MHz;
	}

	Calibration calibration() const override { return calibration_; }

private:
	const RecordingEntry *next(const std::vector<const RecordingEntry *> &list, size_t &pos) const
	{
		if (pos >= list.size()) {
			if (!loop_ || list.empty())
				return nullptr;
			pos = 0;
		}
		return list[pos++];
	}

	std::unique_ptr<FakenectReader> reader_;
	Calibration calibration_;
	bool loop_;
	std::vector<const RecordingEntry *> depth_, rgb_;
	size_t depthPos_ = 0, rgbPos_ = 0;
};

} /* namespace */

void packDepth11(std::span<const uint16_t> depth11, std::span<uint8_t> out)
{
	packBits(depth11, 11, out);
}

void packDepth10(std::span<const uint16_t> depth11, std::span<uint8_t> out)
{
	packBits(depth11, 10, out);
}

void mosaicGrbg(std::span<const uint8_t> rgb, std::span<uint8_t> bayer)
{
	for (int y = 0; y < kFrameHeight; y++) {
		const uint8_t *src = &rgb[size_t(y) * kFrameWidth * 3];
		uint8_t *dst = &bayer[size_t(y) * kFrameWidth];
		/* Channel of each colour site: even rows G R G R, odd rows B G B G. */
		const int even = (y & 1) ? 2 : 1, odd = (y & 1) ? 1 : 0;
		for (int x = 0; x < kFrameWidth; x += 2) {
			dst[x] = src[size_t(x) * 3 + size_t(even)];
			dst[x + 1] = src[size_t(x + 1) * 3 + size_t(odd)];
		}
	}
}

uint16_t rawFromMm(double mm, const Calibration &calibration)
{
	/* Inverse of mm = 10 * (metric * ZPD / (DCL - metric) + ZPD), metric = ((raw - 4 cs) / 4 - 0.375) * ZPPS */
	const double zpd = calibration.zeroPlane.referenceDistanceMm;
	const double zpps = calibration.zeroPlane.referencePixelSizeMm;
	const double dcl = calibration.zeroPlane.dcmosEmitterDistCm;
	const double a = mm / 10.0 - zpd;
	if (mm <= 0 || zpd + a <= 0)
		return kDepthRawNoValue;
	const double metric = a * dcl / (zpd + a);
	const double raw = 4.0 * (metric / zpps + 0.375) + 4.0 * calibration.constShift;
	if (raw < 0 || raw >= kDepthRawNoValue)
		return kDepthRawNoValue;
	return uint16_t(std::lround(raw));
}

std::unique_ptr<FrameSource> makeSyntheticSource()
{
	return std::make_unique<SyntheticSource>();
}

std::unique_ptr<FrameSource> makeRecordingSource(const std::filesystem::path &dir, bool loop)
{
	auto reader = FakenectReader::open(dir);
	if (!reader)
		return nullptr;
	Calibration calibration = defaultCalibration();
	if (auto json = reader->deviceJson()) {
		auto parsed = parseDeviceJson(*json);
		if (!parsed)
			return nullptr;
		calibration = *parsed;
	}
	auto source = std::make_unique<RecordingSource>(std::move(reader), calibration, loop);
	if (source->empty()) {
		log().error("emulator: recording {} has no depth or colour frames", dir.string());
		return nullptr;
	}
	return source;
}

} /* namespace facekiosk::driver::emu */
