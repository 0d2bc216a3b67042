#include "driver/registration.h"

#include <algorithm>
#include <cerrno>
#include <cmath>

#include "driver/log.h"

namespace facekiosk::driver {

namespace {

/* libfreenect registration.c constants; docs/protocol.md §4.6-4.7 */
constexpr double kParameterCoefficient = 4;
constexpr double kShiftScale = 10;
constexpr double kS2dConstOffset = 0.375;
constexpr double kS2dPixelConst = 10;
constexpr int kDepthSensorXRes = 1280;
constexpr int kRegXValScale = 256;
constexpr int kDepthXOffset = 1;
constexpr int kDepthYOffset = 1;

/* Shifts done in 32 bits exactly as the firmware-derived code does; unsigned to keep them defined. */
int64_t shl32(int32_t v, int left, int right)
{
	return int64_t(int32_t(uint32_t(v) << left) >> right);
}

} /* namespace */

std::unique_ptr<Registration> Registration::create(const Calibration &calibration)
{
	const ZeroPlaneInfo &z = calibration.zeroPlane;
	if (!(z.referencePixelSizeMm > 0.f) || !(z.referenceDistanceMm > 0.f) || !(z.dcmosEmitterDistCm > 0.f) ||
	    !std::isfinite(z.referencePixelSizeMm) || !std::isfinite(z.referenceDistanceMm) ||
	    !std::isfinite(z.dcmosEmitterDistCm) || !std::isfinite(z.dcmosRcmosDistCm)) {
		log().error("registration: unusable zero-plane calibration (ZPPS {}, ZPD {}, DCL {})",
			    z.referencePixelSizeMm, z.referenceDistanceMm, z.dcmosEmitterDistCm);
		return nullptr;
	}
	std::unique_ptr<Registration> r(new Registration());
	r->calibration_ = calibration;
	r->buildRawToMm();
	r->buildDepthToRgb();
	r->buildRegistrationTable();
	return r;
}

void Registration::buildRawToMm()
{
	const ZeroPlaneInfo &z = calibration_.zeroPlane;
	const double zpd = z.referenceDistanceMm, zpps = z.referencePixelSizeMm, dcl = z.dcmosEmitterDistCm;
	rawToMm_.assign(2048, kDepthMmNoValue);
	for (int raw = 0; raw < int(kDepthRawNoValue); raw++) {
		const double fixedRefX = ((raw - kParameterCoefficient * calibration_.constShift) / kParameterCoefficient) -
					 kS2dConstOffset;
		const double metric = fixedRefX * zpps;
		const double mm = kShiftScale * ((metric * zpd / (dcl - metric)) + zpd);
		/* Past the pole (metric >= DCL) the formula is meaningless: no value, not UB. */
		if (std::isfinite(mm) && mm > 0 && metric < dcl)
			rawToMm_[raw] = uint16_t(std::min(mm, double(kDepthMmMax)));
	}
}

void Registration::buildDepthToRgb()
{
	const ZeroPlaneInfo &z = calibration_.zeroPlane;
	const double xScale = double(kDepthSensorXRes) / kFrameWidth;
	const double pixelSize = 1.0 / (z.referencePixelSizeMm * xScale * kS2dPixelConst);
	const double pixRgbIr = z.dcmosRcmosDistCm * pixelSize * kS2dPixelConst;
	const double refPx = z.referenceDistanceMm * pixelSize * kS2dPixelConst;
	depthToRgbShift_.assign(kDepthMmMax, 0);
	for (int i = 1; i < int(kDepthMmMax); i++) {
		const double cur = i * pixelSize;
		const double shift = ((pixRgbIr * (cur - refPx) / cur) + kS2dConstOffset) * kRegXValScale;
		depthToRgbShift_[i] = int32_t(std::clamp(shift, -1e9, 1e9));
	}
}

void Registration::buildRegistrationTable()
{
	/* freenect_create_dxdy_tables(): an incremental cubic in fixed point; the update order matters. */
	const RegInfo &ri = calibration_.regInfo;
	int64_t dX0 = shl32(ri.dxStart, 13, 4), dY0 = shl32(ri.dyStart, 13, 4);
	int64_t dXdX0 = shl32(ri.dxdxStart, 11, 3), dXdY0 = shl32(ri.dxdyStart, 11, 3);
	int64_t dYdX0 = shl32(ri.dydxStart, 11, 3), dYdY0 = shl32(ri.dydyStart, 11, 3);
	int64_t dXdXdX0 = shl32(ri.dxdxdxStart, 5, 0) << 3, dYdXdX0 = shl32(ri.dydxdxStart, 5, 0) << 3;
	int64_t dYdYdX0 = shl32(ri.dydydxStart, 5, 0) << 3, dXdXdY0 = shl32(ri.dxdxdyStart, 5, 0) << 3;
	int64_t dYdXdY0 = shl32(ri.dydxdyStart, 5, 0) << 3, dYdYdY0 = shl32(ri.dydydyStart, 5, 0) << 3;

	table_.assign(kFramePixels * 2, 0);
	for (int y = 0; y < kFrameHeight; y++) {
		dXdXdX0 += ri.cx;
		dXdX0 += dYdXdX0 >> 8;
		dYdXdX0 += ri.dx;
		dX0 += dYdX0 >> 6;
		dYdX0 += dYdYdX0 >> 8;
		dYdYdX0 += ri.bx;

		dXdXdY0 += ri.cy;
		dXdY0 += dYdXdY0 >> 8;
		dYdXdY0 += ri.dy;
		dY0 += dYdY0 >> 6;
		dYdY0 += dYdYdY0 >> 8;
		dYdYdY0 += ri.by;

		int64_t X = dX0, XdX = dXdX0, XdXdX = dXdXdX0;
		int64_t Y = dY0, YdX = dXdY0, YdXdX = dXdXdY0;
		for (int x = 0; x < kFrameWidth; x++) {
			const double newX = x + double(X) / (1 << 17) + kDepthXOffset;
			const double newY = y + double(Y) / (1 << 17) + kDepthYOffset;
			int32_t *out = &table_[(size_t(y) * kFrameWidth + x) * 2];
			if (newX < 0 || newY < 0 || newX >= kFrameWidth || newY >= kFrameHeight) {
				out[0] = 2 * kFrameWidth * kRegXValScale;
				out[1] = 0;
			} else {
				out[0] = int32_t(newX * kRegXValScale);
				out[1] = int32_t(newY);
			}
			X += XdX >> 6;
			XdX += XdXdX >> 8;
			XdXdX += ri.ax;
			Y += YdX >> 6;
			YdX += YdXdX >> 8;
			YdXdX += ri.ay;
		}
	}
}

int Registration::depthToMm(std::span<const uint16_t> raw, std::span<uint16_t> mm) const
{
	if (mm.size() < raw.size())
		return -EINVAL;
	const uint16_t *table = rawToMm_.data();
	for (size_t i = 0; i < raw.size(); i++)
		mm[i] = table[raw[i] & 0x7ff];
	return 0;
}

int Registration::registerDepth(std::span<const uint16_t> raw, std::span<uint16_t> mmOut) const
{
	if (raw.size() != kFramePixels || mmOut.size() != kFramePixels)
		return -EINVAL;
	std::fill(mmOut.begin(), mmOut.end(), kDepthMmNoValue);
	const int64_t targetOffset = int64_t(kFrameHeight) * calibration_.padInfo.startLines; /* sic: 480 */
	for (size_t i = 0; i < kFramePixels; i++) {
		const uint16_t mm = rawToMm_[raw[i] & 0x7ff];
		if (mm == kDepthMmNoValue || mm >= kDepthMmMax)
			continue;
		const int32_t nx = (table_[2 * i] + depthToRgbShift_[mm]) / kRegXValScale;
		const int32_t ny = table_[2 * i + 1];
		if (nx < 0 || nx >= kFrameWidth)
			continue;
		const int64_t target = int64_t(ny) * kFrameWidth + nx - targetOffset;
		if (target < 0 || target >= int64_t(kFramePixels))
			continue;
		uint16_t &dst = mmOut[size_t(target)];
		if (dst == kDepthMmNoValue || dst > mm)
			dst = mm;
	}
	return 0;
}

void Registration::cameraToWorld(double x, double y, double mm, double *wx, double *wy) const
{
	/* ZPPS refers to the 1280-wide sensor, hence the factor 2. */
	const double factor = 2 * calibration_.zeroPlane.referencePixelSizeMm * mm / calibration_.zeroPlane.referenceDistanceMm;
	*wx = (x - kFrameWidth / 2) * factor;
	*wy = (y - kFrameHeight / 2) * factor;
}

} /* namespace facekiosk::driver */
