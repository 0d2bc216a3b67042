#pragma once

#include <array>

#include "pipeline/face/landmark_detector.h"

namespace facekiosk::pipeline {

/**
 * \brief How the brow landmarks 17-26 are moved onto the brow's upper edge in the image (docs/pipeline.md,
 * "Brows"). Lengths are in inner eye distances |p39 - p42| (pixels), so they scale with the face.
 */
struct BrowRefinerOptions {
	bool enabled = true;
	float searchIed = 0.25f;    /* half-length of the profile along the face's vertical axis, around dlib's point */
	float stripIed = 0.1f;      /* half-width of the strip averaged across the profile (along the eye line) */
	float edgeIed = 0.05f;      /* half-span of the difference that measures the edge (smooths the Bayer noise) */
	float minContrast = 6.0f;   /* grey levels between the skin above and the brow below: less keeps dlib's point */
	/* A point whose edge lies farther than this from its brow's median shift (or has none) takes the median
	 * shift, when at least minPointsPerBrow of the brow's 5 points found the edge; else the brow keeps dlib's
	 * points. A point that switched between dlib's place and the edge would jump by dlib's offset. */
	float maxDeviationIed = 0.2f;
	int minPointsPerBrow = 3;
	/* The brow's outer ends (17, 26) take their neighbour's shift: half the strip there lies past the
	 * brow's tail, where the edge found may be another one (p26 jumped by 3.5 mm on expressions.json with
	 * a narrower strip and no offset). */
	bool endsFollowNeighbour = true;
	/* The same, by this weight, for the inner ends (21, 22): half their strip lies past the brow's head, over
	 * the glabella and, on a turned face, the nose's side, where their own edge followed the jaw and the
	 * smiles (browInnerR r -0.23 against browInnerUp_R at -25 deg yaw); but the inner end rises most with
	 * browInnerUp, so its neighbour's shift alone under-reads it (docs/ACCURACY.md, "Brows (session 5)").
	 * 0: its own edge; 1: its neighbour's shift. */
	float innerEndNeighbourWeight = 0.5f;
	/* The refined point is placed this far below the edge: where dlib puts the brow points on average
	 * (2 mm below the renders' band edge), so the brow measurements keep their priors. */
	float edgeOffsetIed = 0.06f;
	float minIedPx = 0.0f; /* faces with a smaller inner eye distance (pixels) keep dlib's brows (0: any size) */
};

/**
 * \brief Refines dlib's brow points from the grey image: dlib's shape model regularises the brows, which
 * then under-move and follow the jaw and the eyes. Each brow point is moved along the face's vertical axis
 * (perpendicular to the outer eye corners' line, so roll is handled) to the strongest skin-above,
 * dark-below edge within the search range, located to sub-pixel; without a clear band (no brow, hair,
 * shadow, the edge at the end of the range) dlib's point stays. Allocates nothing. \context pipeline thread
 */
class BrowRefiner
{
public:
	static constexpr int kFirst = 17;
	static constexpr int kLast = 26;
	static constexpr int kCount = kLast - kFirst + 1;
	/* Samples along the profile: 2 * kHalfSamples + 1 over [-searchIed, searchIed]. */
	static constexpr int kHalfSamples = 16;
	static constexpr int kSamples = 2 * kHalfSamples + 1;
	static constexpr int kStripSamples = 5;

	explicit BrowRefiner(const BrowRefinerOptions &options = {}) : options_(options) {}

	/**
	 * \brief Move the brow points of \p points in place. \return how many of the 10 were moved (0 when
	 * disabled or the eyes give no frame)
	 */
	int refine(const GrayView &image, LandmarkPoints *points) noexcept;

	/** \brief The last refine()'s shift of each brow point along the face's up axis, pixels (0: kept). */
	const std::array<float, kCount> &shiftsPx() const { return shiftsPx_; }

private:
	BrowRefinerOptions options_;
	std::array<float, kCount> shiftsPx_{};
};

/**
 * \brief How the upper-lid landmarks 37, 38 (right eye) and 43, 44 (left) are moved onto the lid's edge in
 * the image (docs/pipeline.md, "Upper lids"). dlib's shape model couples the eyes: on a small face it closes
 * both lids when one eye blinks (distance.json at 1.5 m: eyeBlink_R 1.0 during a left blink). The upper
 * lid's edge, skin above and lashes or iris below, is the brows' polarity, so the same search finds it;
 * each eye is searched alone. Lengths in inner eye distances, as BrowRefinerOptions.
 */
struct LidRefinerOptions {
	bool enabled = true;
	float searchIed = 0.4f;     /* half-length of the profile: a blink moves the lid about 0.3 ied */
	float stripIed = 0.12f;     /* half-width of the strip across the lid's middle (37-38, 43-44) */
	float edgeIed = 0.05f;
	float minContrast = 6.0f;
	/* The uppermost edge with this share of the strongest is the lid's (0: the strongest): an open eye's
	 * white above the lower lid is an edge of the same polarity, which won on small faces. */
	float topmostShare = 0.6f;
	/* Where the refined point is placed against the edge, so that the eyelid measurements keep their
	 * priors (at the edge itself eyeWide read up to 1.0 while a person's own rest was learnt). dlib's place
	 * differs by face: 0.099 / 0.103 ied below the edge on the renders' open eyes (left / right,
	 * expressions.json), 0.03-0.05 ied less on the real clips. So by default the offset is each person's own:
	 * the edge's mean displacement from dlib's point, an EMA at offsetRate (the first frames averaged
	 * evenly), is taken off, and a blink (or dlib's closing of the open eye) still moves the point by its
	 * difference from that mean. offsetRate 0: a fixed edgeOffsetIed below the edge. */
	float offsetRate = 0.01f;
	float edgeOffsetIed = 0.1f;
	/* After offsetGateFrames, a frame teaches the mean its offset clamped to this far from the mean (ied;
	 * 0: unclamped): a blink or a wink held for seconds pulled the mean, and the open eye read eyeWide for
	 * seconds after it. Clamped, not skipped, so that a mean learnt on odd first frames still moves. */
	float offsetGateIed = 0.0f;
	int offsetGateFrames = 30;
	/* After offsetGateFrames, an eye whose last eyeBlink weight (refine()'s lastBlink) is above this does
	 * not teach the mean (0: every frame teaches): dlib drags the lid points partly with a blink, so the
	 * offset of a closing eye is not the open eye's, and a wink held for seconds left the open eye reading
	 * eyeWide for seconds after it (yaw_right's neutral 0.49; 0.07 with 0.3, docs/ACCURACY.md). */
	float closingBlinkWeight = 0.3f;
	float minIedPx = 0.0f;
};

/** \brief A person's learnt offset of the upper-lid edge from dlib's points (LidRefinerOptions::offsetRate). */
struct LidOffsets {
	std::array<float, 2> meanIed{}; /* right eye, left eye: the edge above dlib's point, inner eye distances */
	std::array<int, 2> frames{};
};

/** \brief Refines the upper-lid points of both eyes, each eye alone. Allocates nothing. \context pipeline thread */
class LidRefiner
{
public:
	explicit LidRefiner(const LidRefinerOptions &options = {}) : options_(options) {}

	/**
	 * \brief Move 37, 38, 43, 44 in place. \p offsets: the person's learnt offsets, updated (nullptr, or
	 * offsetRate 0: the fixed edgeOffsetIed). \p lastBlink: the person's last eyeBlink_R, eyeBlink_L weights
	 * (LidRefinerOptions::closingBlinkWeight). \return how many of the 4 were moved
	 */
	int refine(const GrayView &image, LandmarkPoints *points, LidOffsets *offsets = nullptr,
		   const std::array<float, 2> &lastBlink = {}) noexcept;

	/** \brief The last refine()'s shift of 37, 38, 43, 44 along the face's up axis, pixels (0: kept). */
	const std::array<float, 4> &shiftsPx() const { return shiftsPx_; }

private:
	LidRefinerOptions options_;
	std::array<float, 4> shiftsPx_{};
};

} /* namespace facekiosk::pipeline */
