#include "pipeline/face/measurements.h"

#include <algorithm>

#include "pipeline/face/generic_face.h"

namespace facekiosk::pipeline {

float innerEyeDistanceM(const Landmarks &lm) noexcept
{
	return (lm.headM[39].head<2>() - lm.headM[42].head<2>()).norm();
}

bool computeMeasurements(const Landmarks &lm, Measurements *out, float normaliserM,
			 const MeasurementDefinitions &defs, MouthState mouth,
			 const std::array<Eigen::Vector3f, kLandmarkCount> *personHeadM) noexcept
{
	/* Frontal-plane coordinates: depth noise along the head's z stays out of the measurements. */
	auto P = [&](int i) { return Eigen::Vector2f(lm.headM[i].x(), lm.headM[i].y()); };
	auto dist = [&](int a, int b) { return (P(a) - P(b)).norm(); };
	auto mean = [&](int from, int to) {
		Eigen::Vector2f s = Eigen::Vector2f::Zero();
		for (int i = from; i <= to; ++i)
			s += P(i);
		return Eigen::Vector2f(s / float(to - from + 1));
	};
	const float w = normaliserM > 0.0f ? normaliserM : dist(39, 42);
	if (!(w > 1e-4f))
		return false;
	const float inv = 1.0f / w;
	Measurements &m = *out;
	auto set = [&](Measurement k, float v) { m[size_t(k)] = v * inv; };
	const Eigen::Vector2f lipLine = 0.66f * P(62) + 0.34f * P(66);
	set(Measurement::MouthOpen, dist(62, 66));
	set(Measurement::MouthWidth, dist(48, 54));
	set(Measurement::LipOffsetX, P(57).x() - P(51).x());
	/* Brows against a reference that does not move with the eyes (MeasurementDefinitions), or the top of
	 * the nose bridge (27), not the eye corners: dlib drags the eye corners down when the eyes close, which
	 * read as raised brows on every blink. */
	const auto &g = genericFace68();
	/* Where a turned face's mouth, lid and nose references go: the person's own head-frame places facing
	 * the camera, so that turning moves them by what dlib does at the turn alone; the generic face's moved
	 * them by the person's difference from it too, a different rest at every yaw for every face (session
	 * 12). The brows' reference takes the person's own sideways place and the generic face's height: with
	 * the person's own height too, three calibration faces' brows gained and one lost as much, and
	 * head_pose's neutral face read browInnerUp_R 0.49 (docs/ACCURACY.md). */
	const auto &own = personHeadM ? *personHeadM : g;
	/* A nose reference moved by `weight` towards its head-frame value on a turned face (the weights'
	 * comment in MeasurementDefinitions). */
	auto towardsHead = [&](float nose, float head, float weight) { return nose + weight * mouth.yawWeight * (head - nose); };
	float bridge = P(27).y();
	if (defs.browRigidReference) {
		const float k = defs.browNoseTipWeight;
		bridge = k * P(30).y() + (g[27].y() - k * g[30].y());
	}
	/* On a turned face the nose wanders against the brows (MeasurementDefinitions::browHeadWeight, and
	 * browFarHeadWeight for the far brow). */
	auto reference = [&](float weight) {
		return Eigen::Vector2f(towardsHead(P(27).x(), own[27].x(), weight), towardsHead(bridge, g[27].y(), weight));
	};
	Eigen::Vector2f nearRef = reference(defs.browHeadWeight);
	const Eigen::Vector2f farRef = reference(defs.browFarHeadWeight);
	if (defs.browNearEyeCornerWeight > 0.0f) {
		const float cornersShift = 0.5f * (P(39).x() + P(42).x() - own[39].x() - own[42].x());
		nearRef.x() = towardsHead(nearRef.x(), own[27].x() + cornersShift, defs.browNearEyeCornerWeight);
	}
	const Eigen::Vector2f &refL = mouth.farSide > 0 ? farRef : nearRef, &refR = mouth.farSide < 0 ? farRef : nearRef;
	const Eigen::Vector2f browL = mean(22, 26), browR = mean(17, 21);
	set(Measurement::BrowEyeL, defs.browDistance ? (browL - refL).norm() : browL.y() - refL.y());
	set(Measurement::BrowEyeR, defs.browDistance ? (browR - refR).norm() : browR.y() - refR.y());
	set(Measurement::BrowInnerL, P(22).y() - refL.y());
	set(Measurement::BrowInnerR, P(21).y() - refR.y());
	set(Measurement::BrowOuterL, P(26).y() - refL.y());
	set(Measurement::BrowOuterR, P(17).y() - refR.y());
	/* dlib moves the lower lids and corners of both eyes when one closes: the upper lid alone, against the
	 * nose bridge below the brows, follows one eye (eyeBlink_R r(meas) 0.87 -> 0.94, docs/ACCURACY.md). */
	if (defs.upperLidFromBridge) {
		const float lidRef = towardsHead(P(28).y(), own[28].y(), defs.lidHeadWeight);
		set(Measurement::EyelidL, 0.5f * (P(43).y() + P(44).y()) - lidRef);
		set(Measurement::EyelidR, 0.5f * (P(37).y() + P(38).y()) - lidRef);
	} else {
		set(Measurement::EyelidL, 0.5f * (dist(43, 47) + dist(44, 46)));
		set(Measurement::EyelidR, 0.5f * (dist(37, 41) + dist(38, 40)));
	}
	set(Measurement::NostrilL, P(42).y() - P(35).y());
	set(Measurement::NostrilR, P(39).y() - P(31).y());
	/* The head-frame references are the person's own values (else the generic face's), so that a neutral
	 * face measures the same either way (the priors stay). */
	const float head = defs.mouthHeadAtYawOnly ? mouth.yawWeight : 1.0f;
	auto cornerRef = [&](float refined) {
		const float line = lipLine.y();
		if (!defs.cornerFromHead)
			return line;
		const float k = defs.cornerJawFactor + refined * (defs.refinedCornerJawFactor - defs.cornerJawFactor);
		const float height = 0.66f * own[62].y() + 0.34f * own[66].y() + k * ((own[62].y() - own[66].y()) - dist(62, 66));
		return line + head * (height - line);
	};
	set(Measurement::CornerL, cornerRef(mouth.refinedWeight[0]) - P(54).y());
	set(Measurement::CornerR, cornerRef(mouth.refinedWeight[1]) - P(48).y());
	/* Also while the head turns (MeasurementDefinitions::halfWidthTurnStartDegS); not mouthShiftX, whose
	 * pose-bias row and prior belong to p33 (with the head frame during turns it read mouthRight 0.65). */
	const float midHead = std::max(head, mouth.turnWeight);
	const float midX = defs.halfWidthFromHead ? P(33).x() + midHead * (own[33].x() - P(33).x()) : P(33).x();
	set(Measurement::HalfWidthL, P(54).x() - midX);
	set(Measurement::HalfWidthR, midX - P(48).x());
	set(Measurement::MouthShiftX, 0.5f * (P(48).x() + P(54).x()) - P(33).x());
	const float noseBase = towardsHead(P(33).y(), own[33].y(), defs.upperLipHeadWeight);
	set(Measurement::UpperLipL, noseBase - P(52).y());
	set(Measurement::UpperLipR, noseBase - P(50).y());
	return true;
}

} /* namespace facekiosk::pipeline */
