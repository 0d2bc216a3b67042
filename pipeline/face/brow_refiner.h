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
	/* The sub-pixel position of the brow's upper edge along the profile, in samples from its centre. */
	bool findEdge(const std::array<float, kSamples> &profile, int edgeSpan, float *position) const noexcept;

	BrowRefinerOptions options_;
	std::array<float, kCount> shiftsPx_{};
};

} /* namespace facekiosk::pipeline */
