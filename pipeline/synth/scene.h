#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/assets/ict_facekit.h"
#include "pipeline/render/renderer.h"
#include "pipeline/synth/kinect_model.h"
#include "pipeline/synth/scenario.h"

namespace facekiosk::pipeline {

/** \brief One synthetic Kinect frame: what the recording stores. */
struct SynthFrame {
	std::vector<uint8_t> rgb;      /* 640*480*3, after the Bayer GRBG mosaic and demosaic round trip */
	std::vector<uint16_t> depth11; /* 640*480 raw 11-bit disparity, 2047 = no value */
	std::vector<float> depthM;     /* the renderer's metric z-buffer before the depth model (0 = nothing) */
	std::vector<uint8_t> rgba;     /* the render before the Bayer round trip */
	std::vector<uint8_t> bayer;    /* the GRBG mosaic */
};

/** \brief The true state of one person in one frame (a truth.csv row). */
struct TruthRow {
	int frame = 0;
	int64_t timestampUs = 0;
	int person = 0;
	HeadPose pose;
	BlendshapeWeights weights{};
};

/** \brief The frame's time stamps: 60 MHz device ticks, frame * 60e6 / fps from 0. */
uint32_t synthTimestamp60MHz(const Scenario &scenario, int frame);

/**
 * \brief Deterministic proportions for `identity` (0 = the generic face): head-frame points are scaled in
 * width, height, nose protrusion (around `noseTipM`) and jaw width by factors 1 + a_k sin(f_k * identity).
 */
void applyIdentity(double identity, const std::array<float, 3> &noseTipM, std::vector<std::array<float, 3>> &positionsM);

/**
 * \brief The project's procedural human head ("ada", pipeline/avatar/) in the IctFaceKit container:
 * neutral mesh, its generated blendshapes by name, its 68 landmark vertices. Its head frame has ICT's
 * axes; its origin is between the eyes at eye level inside the head. \return nullptr on failure, logged
 */
std::unique_ptr<IctFaceKit> proceduralSynthHead();

/**
 * \brief Renders a scenario frame by frame: each person's head (neutral + sum w_i delta_i, identity,
 * pose) and the occluder spheres with the renderer at kKinectColorIntrinsics, then the Kinect depth
 * model and the Bayer round trip.
 *
 * \context the thread that created it (the GL context is per thread)
 */
class SceneRenderer
{
public:
	/** \brief `head` must outlive the renderer. \return nullptr on error, logged */
	static std::unique_ptr<SceneRenderer> create(const Scenario &scenario, const IctFaceKit &head);
	~SceneRenderer();

	/** \brief Render frame `frame` (time frame / fps) into `out`. \return 0 or -errno */
	[[nodiscard]] int render(int frame, SynthFrame &out);
	/** \brief The truth rows of frame `frame`, one per person present, in scenario order. */
	void truth(int frame, std::vector<TruthRow> &rows) const;

private:
	SceneRenderer(const Scenario &scenario, const IctFaceKit &head);

	const Scenario &scenario_;
	const IctFaceKit &head_;
	std::unique_ptr<Renderer> renderer_;
	std::vector<int> personMesh_;
	int sphereMesh_ = -1;
	KinectDepthModel depthModel_;
	std::vector<std::array<float, 3>> positions_, normals_;
	std::vector<DrawItem> items_;
};

/** \brief truth.csv's header: frame,timestamp_us,person,tx,ty,tz,yaw,pitch,roll,<kBlendshapeNames...> */
std::string truthCsvHeader();
/** \brief One truth.csv line (with its newline). */
std::string truthCsvRow(const TruthRow &row);

} /* namespace facekiosk::pipeline */
