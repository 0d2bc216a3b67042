#pragma once

#include <chrono>
#include <string_view>

namespace facekiosk::pipeline {

/** \brief Per-frame outcome of a stage: data, never an exception (STYLE.md section 7). */
enum class StageResult { Ok, Stale, Failed };

struct FaceFrameContext;

/**
 * \brief One step of the face pipeline. configure() allocates every buffer; process() is the hot path
 * (no allocation, no locks, no I/O, no logging above debug). \context pipeline thread
 */
class FaceStage
{
public:
	virtual ~FaceStage() = default;
	virtual std::string_view name() const = 0;
	/** \brief The per-frame time budget this stage is designed for (docs/pipeline.md). */
	virtual std::chrono::microseconds budget() const = 0;
	/** \brief Allocate every buffer for frames of this size. \return 0 or -errno */
	[[nodiscard]] virtual int configure(int width, int height) = 0;
	virtual StageResult process(FaceFrameContext &ctx) noexcept = 0;
};

} /* namespace facekiosk::pipeline */
