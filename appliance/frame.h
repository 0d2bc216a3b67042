#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pipeline/blendshapes.h"

namespace facekiosk::appliance {

/** \brief steady_clock now in nanoseconds: the one clock every per-frame timestamp uses. */
int64_t nowNs();

/** \brief The largest wire frame a source may copy into a SensorFrame: 11-bit packed depth, 640x480. */
inline constexpr size_t kMaxWireFrameBytes = 422400;

/**
 * \brief One sensor frame (depth + RGB of the same instant), a mailbox slot allocated once by
 * allocate(). `capturedNs` is the steady_clock time the frame completed on the USB thread.
 *
 * A source whose USB thread may only copy (STYLE E3) leaves the frame in wire format: it fills
 * depthWire/colourWire and sets `wire`; the pipeline thread then calls FrameSource::prepare(), which
 * converts into depthMm/rgb and clears `wire`.
 */
struct SensorFrame {
	uint64_t sequence = 0;
	int64_t capturedNs = 0;
	uint32_t deviceTimestamp = 0; /* the Kinect's 60 MHz timestamp */
	int width = 0;
	int height = 0;
	std::vector<uint16_t> depthMm;  /* width*height */
	std::vector<uint8_t> rgb;       /* width*height*3 */
	bool wire = false;              /* depthWire/colourWire hold the frame, not yet converted */
	size_t depthWireBytes = 0, colourWireBytes = 0;
	std::vector<uint8_t> depthWire; /* kMaxWireFrameBytes */
	std::vector<uint8_t> colourWire; /* kMaxWireFrameBytes */

	void allocate(int w, int h)
	{
		width = w;
		height = h;
		depthMm.assign(static_cast<size_t>(w) * h, 0);
		rgb.assign(static_cast<size_t>(w) * h * 3, 0);
		depthWire.assign(kMaxWireFrameBytes, 0);
		colourWire.assign(kMaxWireFrameBytes, 0);
	}
};

inline constexpr int kMaxTracks = 8;

/** \brief One tracked visitor as the vision pipeline reports it. */
struct Track {
	int id = -1;                            /* stable while the person stays in view */
	std::array<float, 3> headPositionM{};   /* camera frame, metres (x right, y up, z towards the camera) */
	std::array<float, 3> headRotationRad{}; /* yaw, pitch, roll */
	pipeline::BlendshapeWeights weights{};
	bool learning = false;                  /* expression ranges still being learnt */
};

/*
 * The turn the avatar shows, in radians: the track's yaw, pitch and roll, each clamped to what a visitor
 * in front of a kiosk does (yaw +-45, pitch and roll +-30 degrees). The face pipeline is measured to
 * +-25 deg yaw and +-15 deg pitch; a pose beyond the limits is far more likely a tracking error (a
 * non-face, a poor ICP fit) than a visitor, and an avatar holding a strong turn reads better than one
 * looking at the ceiling.
 */
inline constexpr float kAvatarMaxYawRad = 0.7853982f;   /* 45 deg */
inline constexpr float kAvatarMaxPitchRad = 0.5235988f; /* 30 deg */
inline constexpr float kAvatarMaxRollRad = 0.5235988f;  /* 30 deg */
std::array<float, 3> avatarRotationRad(const Track &track);

/** \brief The pipeline's result for one sensor frame: a mailbox slot, fixed size, no allocation. */
struct PipelineResult {
	uint64_t sequence = 0;
	int64_t capturedNs = 0;
	uint32_t deviceTimestamp = 0; /* of the sensor frame: ties the result to a recording's truth */
	int64_t pipelineStartNs = 0;
	int64_t pipelineDoneNs = 0;
	std::array<Track, kMaxTracks> tracks{};
	int count = 0;
	int selected = -1; /* index into tracks, -1: nobody selected */
	bool valid = false; /* false: the pipeline failed on this frame (status, not an error) */
};

} /* namespace facekiosk::appliance */
