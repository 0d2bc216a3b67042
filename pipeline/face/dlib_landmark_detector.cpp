/* dlib's HOG face detector and 68-point shape predictor behind LandmarkDetector. */
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/face/landmark_detector.h"
#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

namespace fs = std::filesystem;

/* Find the model: the path itself, or its .bz2 decompressed once into the cache. */
std::optional<fs::path> resolveModel(const fs::path &path)
{
	std::error_code ec;
	if (fs::is_regular_file(path, ec))
		return path;
	fs::path packed = path;
	if (path.extension() != ".bz2")
		packed += ".bz2";
	if (!fs::is_regular_file(packed, ec))
		return std::nullopt;
	const char *xdg = std::getenv("XDG_CACHE_HOME");
	const char *home = std::getenv("HOME");
	fs::path cache = xdg && *xdg ? fs::path(xdg) : fs::path(home ? home : "/tmp") / ".cache";
	cache /= "facekiosk";
	fs::create_directories(cache, ec);
	fs::path out = cache / packed.stem();
	if (fs::is_regular_file(out, ec))
		return out;
	/* bzip2 is a dependency of libdlib-data's compressed form only; the Debian package ships it plain. */
	const fs::path tmp = out.string() + ".part";
	const std::string cmd = "bzip2 -dc '" + packed.string() + "' > '" + tmp.string() + "'";
	if (std::system(cmd.c_str()) != 0)
		return std::nullopt;
	fs::rename(tmp, out, ec);
	if (ec)
		return std::nullopt;
	return out;
}

class DlibLandmarkDetector final : public LandmarkDetector
{
public:
	std::string_view name() const override { return "dlib-68"; }

	bool load(const fs::path &model)
	{
		try {
			detector_ = dlib::get_frontal_face_detector();
			dlib::deserialize(model.string()) >> predictor_;
		} catch (const std::exception &e) {
			log().error("cannot load landmark model {}: {}", model.string(), e.what());
			return false;
		}
		if (predictor_.num_parts() != kLandmarkCount) {
			log().error("landmark model {} has {} points, expected {}", model.string(), predictor_.num_parts(),
				    kLandmarkCount);
			return false;
		}
		scaled_.create(960, 1280, CV_8UC1);
		return true;
	}

	int detectFaces(const GrayView &image, const PixelRect &roiIn, float expectedFaceWidthPx,
			std::span<PixelRect> out) noexcept override
	{
		PixelRect roi = roiIn;
		roi.x0 = std::max(0, roi.x0);
		roi.y0 = std::max(0, roi.y0);
		roi.x1 = std::min(image.width, roi.x1);
		roi.y1 = std::min(image.height, roi.y1);
		if (roi.width() < 32 || roi.height() < 32 || out.empty())
			return 0;
		const cv::Mat full(image.height, image.width, CV_8UC1, const_cast<uint8_t *>(image.data), image.stride);
		const cv::Mat src = full(cv::Rect(roi.x0, roi.y0, roi.width(), roi.height()));
		/* HOG finds faces of about 80 px and more: upscale small ones, never beyond the buffer. */
		float scale = expectedFaceWidthPx > 0 ? std::clamp(110.0f / expectedFaceWidthPx, 1.0f, 3.0f) : 1.0f;
		scale = std::min({scale, float(scaled_.cols) / roi.width(), float(scaled_.rows) / roi.height()});
		cv::Mat img = src;
		if (scale > 1.01f) {
			cv::Mat dst = scaled_(cv::Rect(0, 0, int(roi.width() * scale), int(roi.height() * scale)));
			cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_LINEAR);
			img = dst;
		} else {
			scale = 1.0f;
		}
		std::vector<dlib::rectangle> faces;
		try {
			dlib::cv_image<unsigned char> dimg(img);
			faces = detector_(dimg);
		} catch (const std::exception &) {
			return 0;
		}
		int n = 0;
		for (const auto &f : faces) {
			if (n >= int(out.size()))
				break;
			out[n++] = PixelRect{roi.x0 + int(f.left() / scale), roi.y0 + int(f.top() / scale),
					     roi.x0 + int((f.right() + 1) / scale), roi.y0 + int((f.bottom() + 1) / scale)};
		}
		return n;
	}

	bool fit(const GrayView &image, const PixelRect &face, LandmarkPoints *points) noexcept override
	{
		if (face.empty())
			return false;
		const cv::Mat full(image.height, image.width, CV_8UC1, const_cast<uint8_t *>(image.data), image.stride);
		try {
			dlib::cv_image<unsigned char> dimg(full);
			const dlib::full_object_detection shape =
				predictor_(dimg, dlib::rectangle(face.x0, face.y0, face.x1 - 1, face.y1 - 1));
			for (int i = 0; i < kLandmarkCount; ++i) {
				const dlib::point p = shape.part(i);
				(*points)[i] = Eigen::Vector2f(float(p.x()), float(p.y()));
			}
		} catch (const std::exception &) {
			return false;
		}
		return true;
	}

private:
	dlib::frontal_face_detector detector_;
	dlib::shape_predictor predictor_;
	cv::Mat scaled_;
};

} /* namespace */

std::unique_ptr<LandmarkDetector> createDlibLandmarkDetector(const std::string &modelPath)
{
	const auto model = resolveModel(modelPath);
	if (!model) {
		log().error("landmark model {} (or {}.bz2) not found: install libdlib-data", modelPath, modelPath);
		return nullptr;
	}
	auto detector = std::make_unique<DlibLandmarkDetector>();
	if (!detector->load(*model))
		return nullptr;
	return detector;
}

} /* namespace facekiosk::pipeline */
