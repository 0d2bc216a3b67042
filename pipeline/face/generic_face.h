#pragma once

#include <array>

#include <Eigen/Core>

#include "pipeline/face/face_types.h"

namespace facekiosk::pipeline {

/**
 * \brief A generic adult face: the 68 iBUG points in the head frame (metres), generated from simple curves
 * (jaw arc, brow arcs, eye and lip ellipses) at average proportions. Used by the RGB-only PnP pose.
 */
const std::array<Eigen::Vector3f, kLandmarkCount> &genericFace68();

/** \brief Euler helpers for FacePose (see face_types.h for the convention). */
Eigen::Matrix3f rotationFromEuler(float yawRad, float pitchRad, float rollRad);

} /* namespace facekiosk::pipeline */
