#pragma once

/* Test helpers: analytic depth images of ellipsoid heads and a landmark detector that knows the truth. */
#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/face/face_types.h"
#include "pipeline/face/generic_face.h"
#include "pipeline/face/landmark_detector.h"

namespace facekiosk::test {

using pipeline::ColorIntrinsics;
using pipeline::FacePose;

struct SceneHead {
	FacePose pose;
	bool visible = true;
	bool faceVisible = true; /* false: its depth is there, the detector finds no face (a shoulder, a coat) */
	bool torso = false;
};

/* Ellipsoid head (head frame centre (0, 0.015, 0), semi-axes 7.8 x 11.5 x 10.5 cm) plus an optional torso. */
inline void renderDepth(const std::vector<SceneHead> &heads, const ColorIntrinsics &K, int w, int h,
			uint16_t wallMm, std::vector<uint16_t> *depth)
{
	depth->assign(size_t(w) * h, wallMm);
	const Eigen::Vector3f axes(0.078f, 0.115f, 0.105f), centre(0, 0.015f, 0);
	for (int v = 0; v < h; ++v) {
		for (int u = 0; u < w; ++u) {
			const Eigen::Vector3f d((u - K.cx) / K.fx, -(v - K.cy) / K.fy, 1.0f);
			float best = wallMm ? wallMm * 0.001f : 1e9f;
			for (const SceneHead &s : heads) {
				if (!s.visible)
					continue;
				const Eigen::Matrix3f Rt = s.pose.rotation.transpose();
				const Eigen::Vector3f o = (Rt * (-s.pose.translationM) - centre).cwiseQuotient(axes);
				const Eigen::Vector3f dd = (Rt * d).cwiseQuotient(axes);
				const float a = dd.squaredNorm(), b = 2 * o.dot(dd), c = o.squaredNorm() - 1;
				const float disc = b * b - 4 * a * c;
				if (disc >= 0) {
					const float t = (-b - std::sqrt(disc)) / (2 * a);
					if (t > 0 && t < best)
						best = t;
				}
				if (s.torso) {
					/* a 40 cm wide box from the neck down, 8 cm behind the face plane */
					const Eigen::Vector3f &p = s.pose.translationM;
					const float z = p.z() + 0.02f;
					const float x = d.x() * z, y = d.y() * z;
					if (std::fabs(x - p.x()) < 0.2f && y < p.y() - 0.14f && z < best)
						best = z;
					if (std::fabs(x - p.x()) < 0.05f && y < p.y() - 0.08f && y >= p.y() - 0.14f && z < best)
						best = z;
				}
			}
			(*depth)[size_t(v) * w + u] = best < 9.0f ? uint16_t(std::lround(best * 1000.0f)) : 0;
		}
	}
}

inline Eigen::Vector2f project(const Eigen::Vector3f &p, const ColorIntrinsics &K)
{
	return {K.fx * p.x() / p.z() + K.cx, -K.fy * p.y() / p.z() + K.cy};
}

/* Landmarks of the generic face under the true pose; mouthOpenM moves the lower lip down. */
class TruthDetector final : public pipeline::LandmarkDetector
{
public:
	TruthDetector(const ColorIntrinsics &K, const std::vector<SceneHead> *heads) : K_(K), heads_(heads)
	{
		fittedBoxes.reserve(kFittedBoxesKept); /* recording allocates nothing (the no-allocation tests) */
	}
	static constexpr size_t kFittedBoxesKept = 64;
	std::string_view name() const override { return "truth"; }
	float mouthOpenM = 0.0f;
	Eigen::Vector2f biasPx{0.0f, 0.0f}; /* added to every fitted landmark: a fit that drifted off the face */
	Eigen::Vector2f noseBiasPx{0.0f, 0.0f}; /* added to the nose's landmarks 27-35 only: a fit in another state */
	pipeline::PixelRect lastFitBox{};   /* the box of the last fit() call */
	std::vector<pipeline::PixelRect> fittedBoxes; /* each fit() call's box, the first kFittedBoxesKept after a clear */
	/* Each fit lands |its box's centre - the face box's centre| (x, pixels) to the right: a fit that moves
	 * with its box, and not linearly, so that a mean of fits shows as a mean. */
	bool offsetByBoxDistance = false;

	int detectFaces(const pipeline::GrayView &, const pipeline::PixelRect &roi, float,
			std::span<pipeline::PixelRect> out) noexcept override
	{
		int n = 0;
		for (const SceneHead &s : *heads_) {
			if (!s.visible || !s.faceVisible || n >= int(out.size()))
				continue;
			const pipeline::PixelRect b = box(s);
			const int cx = (b.x0 + b.x1) / 2, cy = (b.y0 + b.y1) / 2;
			if (cx >= roi.x0 && cx < roi.x1 && cy >= roi.y0 && cy < roi.y1)
				out[size_t(n++)] = b;
		}
		return n;
	}

	bool fit(const pipeline::GrayView &, const pipeline::PixelRect &face, pipeline::LandmarkPoints *points) noexcept override
	{
		lastFitBox = face;
		if (fittedBoxes.size() < kFittedBoxesKept)
			fittedBoxes.push_back(face);
		const int cx = (face.x0 + face.x1) / 2, cy = (face.y0 + face.y1) / 2;
		for (const SceneHead &s : *heads_) {
			const pipeline::PixelRect b = box(s);
			if (!s.visible || !s.faceVisible || std::abs((b.x0 + b.x1) / 2 - cx) > b.width() / 2 || std::abs((b.y0 + b.y1) / 2 - cy) > b.height() / 2)
				continue;
			points3d(s, points);
			const float boxOffsetPx =
				offsetByBoxDistance ? std::fabs(0.5f * float(face.x0 + face.x1 - b.x0 - b.x1)) : 0.0f;
			for (auto &q : *points)
				q += biasPx + Eigen::Vector2f(boxOffsetPx, 0.0f);
			for (int i = 27; i <= 35; ++i)
				(*points)[size_t(i)] += noseBiasPx;
			return true;
		}
		return false;
	}

	void points3d(const SceneHead &s, pipeline::LandmarkPoints *points) const
	{
		const auto &face = pipeline::genericFace68();
		for (int i = 0; i < pipeline::kLandmarkCount; ++i) {
			Eigen::Vector3f p = face[size_t(i)];
			if (i >= 55 && i <= 59) /* lower outer lip */
				p.y() -= mouthOpenM;
			if (i >= 65) /* lower inner lip */
				p.y() -= mouthOpenM;
			(*points)[size_t(i)] = project(s.pose.rotation * p + s.pose.translationM, K_);
		}
	}

	/* The x centre of the box detectFaces() gives for this head (pixels). */
	float faceBoxCentreX(const SceneHead &s) const
	{
		const pipeline::PixelRect b = box(s);
		return 0.5f * float(b.x0 + b.x1);
	}

private:
	pipeline::PixelRect box(const SceneHead &s) const
	{
		pipeline::LandmarkPoints p;
		points3d(s, &p);
		float x0 = 1e9f, x1 = -1e9f, y0 = 1e9f, y1 = -1e9f;
		for (const auto &q : p) {
			x0 = std::min(x0, q.x());
			x1 = std::max(x1, q.x());
			y0 = std::min(y0, q.y());
			y1 = std::max(y1, q.y());
		}
		return {int(x0), int(y0), int(x1), int(y1)};
	}

	ColorIntrinsics K_;
	const std::vector<SceneHead> *heads_;
};

} /* namespace facekiosk::test */
