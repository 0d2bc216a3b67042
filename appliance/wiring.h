#pragma once

#include <memory>
#include <string>
#include <vector>

#include "appliance/config.h"
#include "appliance/sources.h"

namespace facekiosk::appliance {

/*
 * The adapters from the other folders' classes to the appliance's interfaces (sources.h). They live in
 * facekiosk_appliance (not the core), the only library that links driver/ and pipeline/.
 */

/** \brief "builtin" plus the default avatars built into the pipeline ("ada", "pip"). */
std::vector<std::string> embeddedAvatarNames();

/**
 * \brief The avatars of avatar.names: "builtin" is the 2D built-in avatar, a default avatar name is built by
 * the avatar generator, any other name is an avatar package in avatar.directory; the GL ones are drawn
 * by pipeline/avatar's AvatarRenderer (created on the render thread in configure()).
 */
std::unique_ptr<AvatarView> createAvatarView(const Config &config);

/** \brief pipeline/face's FacePipeline behind ExpressionSource. \return nullptr on failure, logged */
std::unique_ptr<ExpressionSource> createFaceExpressionSource(const Config &config);

} /* namespace facekiosk::appliance */

namespace facekiosk::appliance {

/** \brief The Kinect v1 through driver/KinectDevice (libusb), behind FrameSource. */
std::unique_ptr<FrameSource> createKinectFrameSource(const Config &config);

} /* namespace facekiosk::appliance */
