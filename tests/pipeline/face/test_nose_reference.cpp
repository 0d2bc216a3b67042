/*
 * Session 6: on a turned face the eyelids, brows and upper lip are measured against the head frame instead of
 * dlib's nose, which jumps against the eyes between neutral frames at yaw (docs/ACCURACY.md, "False
 * activations on a neutral face (session 6)"); and eyeWide still answers a real wide eye.
 */
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "pipeline/face/expression.h"
#include "pipeline/face/generic_face.h"
#include "pipeline/face/measurements.h"

using namespace facekiosk::pipeline;

namespace {

constexpr int kNose[] = {27, 28, 29, 30, 31, 32, 33, 34, 35};
constexpr int kUpperLids[] = {37, 38, 43, 44};

/* The generic face in its head frame; the nose moved down by noseDropM, the upper lids raised by lidUpM. */
Landmarks face(float noseDropM, float lidUpM = 0.0f)
{
	Landmarks lm;
	const auto &g = genericFace68();
	for (int i = 0; i < kLandmarkCount; ++i)
		lm.headM[size_t(i)] = g[size_t(i)];
	for (int i : kNose)
		lm.headM[size_t(i)].y() -= noseDropM;
	for (int i : kUpperLids)
		lm.headM[size_t(i)].y() += lidUpM;
	lm.valid = true;
	return lm;
}

Measurements measure(const Landmarks &lm, float yawWeight, const MeasurementDefinitions &defs = {})
{
	Measurements m{};
	MouthState mouth;
	mouth.yawWeight = yawWeight;
	EXPECT_TRUE(computeMeasurements(lm, &m, 0.0f, defs, mouth));
	return m;
}

float at(const Measurements &m, Measurement k) { return m[size_t(k)]; }

constexpr Measurement kNoseReferenced[] = {Measurement::EyelidL, Measurement::EyelidR, Measurement::BrowInnerL,
					   Measurement::BrowInnerR, Measurement::BrowEyeL, Measurement::UpperLipL,
					   Measurement::UpperLipR};

} /* namespace */

/* The generic neutral face measures the same at any yaw weight: the priors hold either way. */
TEST(NoseReference, GenericFaceMeasuresTheSameAtAnyYawWeight)
{
	const Measurements frontal = measure(face(0.0f), 0.0f), turned = measure(face(0.0f), 1.0f);
	for (int i = 0; i < kMeasurementCount; ++i)
		EXPECT_NEAR(frontal[size_t(i)], turned[size_t(i)], 1e-5f) << kMeasurementNames[size_t(i)];
}

/* A nose 2.5 mm low (yaw_left frame 208): facing the camera it moves the nose-referenced measurements (the
 * nose is the reference there); turned, with the head-frame references, it moves none of them. */
TEST(NoseReference, ATurnedFaceIgnoresTheNose)
{
	const float dropM = 0.0025f;
	const float ied = (genericFace68()[39] - genericFace68()[42]).head<2>().norm();
	MeasurementDefinitions full;
	full.lidHeadWeight = full.browHeadWeight = full.upperLipHeadWeight = 1.0f;
	const Measurements rest = measure(face(0.0f), 1.0f, full);
	const Measurements frontal = measure(face(dropM), 0.0f, full), turned = measure(face(dropM), 1.0f, full);
	MeasurementDefinitions old;
	old.lidHeadWeight = old.browHeadWeight = old.upperLipHeadWeight = 0.0f;
	const Measurements turnedOld = measure(face(dropM), 1.0f, old);
	for (Measurement k : kNoseReferenced) {
		SCOPED_TRACE(kMeasurementNames[size_t(k)]);
		EXPECT_NEAR(at(turned, k), at(rest, k), 1e-5f);
		EXPECT_GT(std::fabs(at(turnedOld, k) - at(rest, k)), 0.2f * dropM / ied);
	}
	/* The eyelids against p28: the whole drop, facing the camera and with the old definition. */
	EXPECT_NEAR(at(frontal, Measurement::EyelidL) - at(rest, Measurement::EyelidL), dropM / ied, 1e-4f);
	EXPECT_NEAR(at(turnedOld, Measurement::EyelidR) - at(rest, Measurement::EyelidR), dropM / ied, 1e-4f);
	/* Half-way turned: half the drop. */
	const Measurements half = measure(face(dropM), 0.5f, full);
	EXPECT_NEAR(at(half, Measurement::EyelidL) - at(rest, Measurement::EyelidL), 0.5f * dropM / ied, 1e-4f);
	/* The defaults, turned: the lids take half of the head frame, the upper lip all of it, the brows none. */
	const Measurements byDefault = measure(face(dropM), 1.0f);
	EXPECT_NEAR(at(byDefault, Measurement::EyelidL) - at(rest, Measurement::EyelidL), 0.5f * dropM / ied, 1e-4f);
	EXPECT_NEAR(at(byDefault, Measurement::UpperLipL), at(rest, Measurement::UpperLipL), 1e-5f);
	EXPECT_NEAR(at(byDefault, Measurement::BrowInnerL), at(turnedOld, Measurement::BrowInnerL), 1e-5f);
}

/*
 * A turned face whose nose jumps 2.5 mm every other frame (dlib at yaw) and blinks now and then: the nose
 * must not read as eyeWide, and a real wide eye (the generic face's eyeWide) must still read as eyeWide,
 * turned or facing the camera.
 */
TEST(NoseReference, EyeWideAnswersTheLidsNotTheNose)
{
	const size_t wideL = *blendshapeIndex("eyeWide_L"), wideR = *blendshapeIndex("eyeWide_R");
	for (const bool headAtYaw : {true, false}) {
		for (const float yawWeight : {1.0f, 0.0f}) {
			SCOPED_TRACE(std::string(headAtYaw ? "head frame at yaw" : "nose always") +
				     (yawWeight > 0.0f ? ", turned" : ", facing"));
			MeasurementDefinitions defs;
			defs.lidHeadWeight = defs.browHeadWeight = defs.upperLipHeadWeight = headAtYaw ? 1.0f : 0.0f;
			ExpressionOptions o;
			o.measurements = ExpressionOptions::defaultMeasurementConfigs(defs);
			ExpressionEstimator e;
			e.configure(o);
			const Measurements neutral = measure(face(0.0f), yawWeight, defs);
			const Measurements blink = measure(face(0.0f, -0.006f), yawWeight, defs);
			for (int i = 0; i < 300; ++i) /* 10 s: neutral, a blink every second */
				e.update(i % 30 < 5 ? blink : neutral, 0.9f);
			const Measurements noseLow = measure(face(0.0025f), yawWeight, defs);
			float falseMax = 0.0f;
			for (int i = 0; i < 10; ++i) {
				e.update(i % 2 ? noseLow : neutral, 0.9f);
				falseMax = std::max({falseMax, e.weights()[wideL], e.weights()[wideR]});
			}
			const bool nose = yawWeight == 0.0f || !headAtYaw; /* the nose is the reference */
			if (nose)
				EXPECT_GT(falseMax, 0.3f); /* why the nose goes at yaw */
			else
				EXPECT_LT(falseMax, 0.05f);
			for (int i = 0; i < 10; ++i)
				e.update(neutral, 0.9f);
			/* The generic face's eyeWide: the upper lids raised by the prior's high span. */
			const float ied = (genericFace68()[39] - genericFace68()[42]).head<2>().norm();
			const float wideM = o.measurements[size_t(Measurement::EyelidL)].prior.highSpan * ied;
			const Measurements wide = measure(face(0.0f, wideM), yawWeight, defs);
			for (int i = 0; i < 10; ++i)
				e.update(wide, 0.9f);
			EXPECT_GT(e.weights()[wideL], 0.8f);
			EXPECT_GT(e.weights()[wideR], 0.8f);
			EXPECT_LT(e.weights()[*blendshapeIndex("eyeBlink_L")], 0.01f);
		}
	}
}

/*
 * An eye that never widens teaches no high end: its learned span beyond rest is the jitter, floored at
 * restSideMinSpanFraction of the prior's. With the prior's whole span a lid 2.5 % of the inner eye distance
 * above rest (three_people's squinting smiles pulled the rest that low) stays below 0.1, and the generic
 * face's eyeWide (its lid raised by the prior's high span) still reads as a wide eye; with 0.6 (before session
 * 6) the same lid read eyeWide 0.2.
 */
TEST(NoseReference, AnEyeThatNeverWidenedNeedsARealOpening)
{
	const size_t wideL = *blendshapeIndex("eyeWide_L");
	const size_t lid = size_t(Measurement::EyelidL);
	for (const float fraction : {ExpressionOptions{}.restSideMinSpanFraction, 0.6f}) {
		SCOPED_TRACE(fraction);
		ExpressionOptions o;
		o.restSideMinSpanFraction = fraction;
		const float highSpan = o.measurements[lid].prior.highSpan;
		ExpressionEstimator e;
		e.configure(o);
		const Measurements neutral = measure(face(0.0f), 0.0f);
		for (int i = 0; i < 300; ++i) { /* 10 s at rest with a little jitter and a blink every second */
			Measurements m = neutral;
			m[lid] += i % 30 < 5 ? -0.15f : (i % 2 ? 0.002f : -0.002f);
			e.update(m, 0.9f);
		}
		const float rest = e.ranges()[lid].rest;
		Measurements m = neutral;
		m[lid] = rest + 0.025f;
		for (int i = 0; i < 30; ++i)
			e.update(m, 0.9f);
		if (fraction >= 1.0f)
			EXPECT_LT(e.weights()[wideL], 0.1f);
		else
			EXPECT_GT(e.weights()[wideL], 0.15f);
		m[lid] = rest + highSpan;
		for (int i = 0; i < 10; ++i)
			e.update(m, 0.9f);
		EXPECT_GT(e.weights()[wideL], 0.8f);
	}
}
