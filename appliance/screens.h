#pragma once

#include <span>
#include <string>
#include <vector>

#include "appliance/canvas.h"
#include "appliance/state.h"

namespace facekiosk::appliance {

/**
 * \brief The screens a visitor and an operator see besides the avatar: starting, no camera, attract, the
 * switching banner and the status overlay. configure() pre-renders every text; painting allocates nothing
 * except setStatusLines(), which the render thread calls at most once per second while the overlay shows.
 * \context render thread
 */
class ScreenPainter
{
public:
	void configure(int width, int height, std::span<const std::string> avatarNames);

	void paintStarting(Canvas &c, int64_t nowNs) const;
	void paintNoCamera(Canvas &c, int64_t nowNs) const;
	void paintAttract(Canvas &c, int64_t nowNs) const;
	/** \brief Over the avatar: "following the next visitor" or the new avatar's name; `progress` 0..1. */
	void paintSwitching(Canvas &c, bool avatarChange, int avatarIndex, float progress) const;

	void setStatusLines(std::span<const std::string> lines);
	void paintStatus(Canvas &c) const;

private:
	void spinner(Canvas &c, float cx, float cy, float r, int64_t nowNs, Rgb colour) const;
	TextMask startingTitle_, startingSub_;
	TextMask noCameraTitle_, noCameraSub1_, noCameraSub2_;
	TextMask attractTitle_, attractSub_;
	TextMask switchPerson_;
	std::vector<TextMask> switchAvatar_;
	std::vector<TextMask> status_;
	int width_ = 0, height_ = 0;
	float scale_ = 1.0f;
};

} /* namespace facekiosk::appliance */
