#include "pipeline/synth/kinect_model.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace facekiosk::pipeline {

namespace {

constexpr double kParameterCoefficient = 4.0; /* libfreenect registration.c */
constexpr double kS2dConstOffset = 0.375;

/* splitmix64: a small, fast, platform-independent generator, so renders match across machines. */
struct Rng {
	uint64_t state;
	uint64_t next()
	{
		uint64_t z = (state += 0x9e3779b97f4a7c15ull);
		z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
		z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
		return z ^ (z >> 31);
	}
	double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
	double gaussian()
	{
		/* Box-Muller; 1 - u keeps the logarithm finite. */
		const double u = 1.0 - uniform(), v = uniform();
		return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
	}
};

} /* namespace */

double kinectRawToMm(double raw, const KinectDepthCalibration &cal)
{
	if (raw >= kKinectRawNoValue)
		return 0.0;
	const double fixedRefX = (raw - kParameterCoefficient * cal.constShift) / kParameterCoefficient - kS2dConstOffset;
	const double metric = fixedRefX * cal.referencePixelSizeMm;
	return 10.0 * (metric * cal.referenceDistanceMm / (cal.emitterDistanceCm - metric) + cal.referenceDistanceMm);
}

double kinectMmToRaw(double mm, const KinectDepthCalibration &cal)
{
	const double m = mm / 10.0 - cal.referenceDistanceMm;
	const double metric = m * cal.emitterDistanceCm / (cal.referenceDistanceMm + m);
	const double fixedRefX = metric / cal.referencePixelSizeMm;
	return kParameterCoefficient * (fixedRefX + kS2dConstOffset) + kParameterCoefficient * cal.constShift;
}

KinectDepthModel::KinectDepthModel(const DepthNoise &noise, const CameraIntrinsics &camera,
				   const KinectDepthCalibration &cal)
	: noise_(noise), camera_(camera), cal_(cal),
	  work_(static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height))
{
}

void KinectDepthModel::convert(std::span<const float> depthM, std::span<uint16_t> raw11, uint64_t seed, uint64_t frame)
{
	const int w = camera_.width, h = camera_.height;
	Rng rng{seed * 0x2545f4914f6cdd1dull + frame * 0x9e3779b97f4a7c15ull + 1};

	for (std::size_t i = 0; i < work_.size(); ++i) {
		const float z = depthM[i];
		work_[i] = (z >= kKinectMinRangeM && z <= kKinectMaxRangeM) ? z : 0.0f;
	}

	/*
	 * Projector shadows: a point at column u is lit by the projector column u - f*b/z. Scanning from the
	 * right, a point whose projector column is not left of every lit one so far is hidden from the
	 * projector by something nearer, so no pattern lands on it: the shadow falls left of near objects.
	 */
	if (noise_.shadows && noise_.baselineM > 0) {
		const double fb = camera_.fxPx * noise_.baselineM;
		for (int y = 0; y < h; ++y) {
			float *row = &work_[static_cast<std::size_t>(y) * w];
			double minColumn = 1e30;
			for (int x = w - 1; x >= 0; --x) {
				if (row[x] <= 0.0f)
					continue;
				const double p = x - fb / row[x];
				if (p > minColumn + 0.5)
					row[x] = -row[x]; /* shadowed; the sign keeps the value for the edge test */
				else
					minColumn = std::min(minColumn, p);
			}
		}
	}

	for (int y = 0; y < h; ++y) {
		for (int x = 0; x < w; ++x) {
			const std::size_t i = static_cast<std::size_t>(y) * w + x;
			const float z = work_[i];
			if (z <= 0.0f) {
				raw11[i] = kKinectRawNoValue;
				continue;
			}
			/* Edge dropout: the correlation window straddles two depths and fails to match. */
			bool edge = false;
			auto check = [&](int nx, int ny) {
				if (nx < 0 || ny < 0 || nx >= w || ny >= h)
					return;
				const float n = std::fabs(depthM[static_cast<std::size_t>(ny) * w + nx]);
				edge = edge || n <= 0.0f || std::fabs(n - z) > noise_.edgeJumpM;
			};
			check(x - 1, y);
			check(x + 1, y);
			check(x, y - 1);
			check(x, y + 1);
			const double u = rng.uniform();
			if ((edge && u < noise_.edgeDropout) || rng.uniform() < noise_.speckleDropout) {
				raw11[i] = kKinectRawNoValue;
				continue;
			}
			double raw = kinectMmToRaw(z * 1000.0, cal_);
			if (noise_.sigmaRaw > 0)
				raw += noise_.sigmaRaw * rng.gaussian();
			raw11[i] = static_cast<uint16_t>(std::clamp(std::lround(raw), 0l, 2046l));
		}
	}
}

void bayerMosaicGrbg(std::span<const uint8_t> rgb, std::span<uint8_t> bayer, int width, int height)
{
	for (int y = 0; y < height; ++y) {
		for (int x = 0; x < width; ++x) {
			const std::size_t i = static_cast<std::size_t>(y) * width + x;
			/* GRBG: G on (even, even) and (odd, odd), R on even rows' odd columns, B on odd rows' even ones. */
			const int channel = (y % 2 == x % 2) ? 1 : (y % 2 == 0 ? 0 : 2);
			bayer[i] = rgb[3 * i + channel];
		}
	}
}

void bayerDemosaicGrbg(std::span<const uint8_t> bayer, std::span<uint8_t> rgb, int width, int height)
{
	const cv::Mat in(height, width, CV_8UC1, const_cast<uint8_t *>(bayer.data()));
	cv::Mat out(height, width, CV_8UC3, rgb.data());
	/* OpenCV names Bayer patterns by row 1's second and third pixels: GRBG is its "GB". */
	cv::cvtColor(in, out, cv::COLOR_BayerGB2RGB);
}

} /* namespace facekiosk::pipeline */
