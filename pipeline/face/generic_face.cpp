#include "pipeline/face/generic_face.h"

#include <cmath>
#include <numbers>

namespace facekiosk::pipeline {

Eigen::Matrix3f rotationFromEuler(float yaw, float pitch, float roll)
{
	const Eigen::Matrix3f ry = Eigen::AngleAxisf(-yaw, Eigen::Vector3f::UnitY()).toRotationMatrix();
	const Eigen::Matrix3f rx = Eigen::AngleAxisf(pitch, Eigen::Vector3f::UnitX()).toRotationMatrix();
	const Eigen::Matrix3f rz = Eigen::AngleAxisf(-roll, Eigen::Vector3f::UnitZ()).toRotationMatrix();
	return ry * rx * rz;
}

/* R = Ry(-yaw) Rx(pitch) Rz(-roll): R(1,2) = -sin(pitch), R(0,2) = -sin(yaw) cos(pitch), R(1,0) = -cos(pitch) sin(roll). */
float FacePose::pitchRad() const { return std::asin(std::clamp(-rotation(1, 2), -1.0f, 1.0f)); }
float FacePose::yawRad() const { return -std::atan2(rotation(0, 2), rotation(2, 2)); }
float FacePose::rollRad() const { return -std::atan2(rotation(1, 0), rotation(1, 1)); }

FacePose FacePose::fromEuler(float yawRad, float pitchRad, float rollRad, const Eigen::Vector3f &tM)
{
	FacePose p;
	p.rotation = rotationFromEuler(yawRad, pitchRad, rollRad);
	p.translationM = tM;
	return p;
}

namespace {

std::array<Eigen::Vector3f, kLandmarkCount> makeFace()
{
	/* Built in centimetres with the face towards +z, then converted to the head frame (metres, z negated). */
	std::array<Eigen::Vector3f, kLandmarkCount> p{};
	const float pi = std::numbers::pi_v<float>;
	for (int i = 0; i <= 16; ++i) { /* jaw: a half ellipse from ear to ear through the chin */
		const float phi = pi * float(i) / 16.0f;
		const float s = std::max(0.0f, std::sin(phi)); /* sin(pi) is slightly negative in float */
		p[size_t(i)] = {-7.4f * std::cos(phi), 3.7f - 11.3f * std::pow(s, 1.3f), 3.7f + 6.7f * s * s};
	}
	for (int i = 0; i < 5; ++i) { /* brows: arcs rising towards the middle of each brow */
		const float t = float(i) / 4.0f;
		const float x = -5.8f + 4.6f * t, y = 5.2f + 1.1f * std::sin(pi * (0.3f + 0.7f * t)), z = 7.9f + 2.8f * t;
		p[size_t(17 + i)] = {x, y, z};
		p[size_t(26 - i)] = {-x, y, z};
	}
	for (int i = 0; i < 4; ++i) /* nose bridge down to the tip */
		p[size_t(27 + i)] = {0.0f, 3.7f - 1.1f * float(i), 10.7f + 0.8f * float(i)};
	for (int i = 0; i < 5; ++i) { /* nostrils */
		const float x = -1.3f + 0.65f * float(i);
		p[size_t(31 + i)] = {x, -1.1f - 0.1f * (i == 2), 11.6f - 0.7f * (x / 1.3f) * (x / 1.3f)};
	}
	/* eye outline relative to the eye centre, from the outer corner over the upper lid */
	const float eye[6][2] = {{-1.35f, -0.1f}, {-0.75f, 0.4f}, {0.35f, 0.4f}, {1.35f, -0.2f}, {0.45f, -0.4f}, {-0.75f, -0.4f}};
	const int mirror[6] = {45, 44, 43, 42, 47, 46};
	for (int i = 0; i < 6; ++i) {
		const float z = 9.4f - 0.5f * std::fabs(eye[i][0]) / 1.35f;
		p[size_t(36 + i)] = {-3.15f + eye[i][0], 3.5f + eye[i][1], z};
		p[size_t(mirror[i])] = {3.15f - eye[i][0], 3.5f + eye[i][1], z};
	}
	auto lipZ = [](float x) { return 11.8f - 1.6f * (x / 2.5f) * (x / 2.5f); };
	for (int i = 0; i < 12; ++i) { /* outer lips, from the right corner over the upper lip */
		const float a = pi - 2.0f * pi * float(i) / 12.0f;
		const float x = 2.5f * std::cos(a), y = -3.4f + (std::sin(a) > 0 ? 0.95f : 1.0f) * std::sin(a);
		p[size_t(48 + i)] = {x, y, lipZ(x)};
	}
	for (int i = 0; i < 8; ++i) { /* inner lips */
		const float a = pi - 2.0f * pi * float(i) / 8.0f;
		const float x = 2.2f * std::cos(a), y = -3.4f + 0.1f * std::sin(a);
		p[size_t(60 + i)] = {x, y, lipZ(x)};
	}
	for (auto &v : p)
		v = Eigen::Vector3f(v.x(), v.y(), -v.z()) * 0.01f;
	return p;
}

} /* namespace */

const std::array<Eigen::Vector3f, kLandmarkCount> &genericFace68()
{
	static const std::array<Eigen::Vector3f, kLandmarkCount> face = makeFace();
	return face;
}

} /* namespace facekiosk::pipeline */
