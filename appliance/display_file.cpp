/* The file sink and the null sink: headless use, the demo without a screen, and tests. */
#include <cerrno>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "appliance/display.h"
#include "appliance/log.h"

namespace facekiosk::appliance {

namespace {

class FileDisplay : public Display
{
public:
	FileDisplay(std::string path, int fps) : path_(std::move(path)), fps_(fps) {}

	std::string_view name() const override { return "file"; }

	int configure(int width, int height) override
	{
		namespace fs = std::filesystem;
		bgr_.create(height, width, CV_8UC3);
		std::string ext = fs::path(path_).extension().string();
		if (ext == ".avi" || ext == ".mp4" || ext == ".mkv") {
			int fourcc = ext == ".mp4" ? cv::VideoWriter::fourcc('m', 'p', '4', 'v')
						   : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
			std::error_code ec;
			if (fs::path(path_).has_parent_path())
				fs::create_directories(fs::path(path_).parent_path(), ec);
			if (!writer_.open(path_, cv::CAP_FFMPEG, fourcc, fps_, cv::Size(width, height)) &&
			    !writer_.open(path_, fourcc, fps_, cv::Size(width, height))) {
				log().error("display.file_path: cannot open video file {} for writing", path_);
				return -EIO;
			}
			video_ = true;
			return 0;
		}
		std::error_code ec;
		fs::create_directories(path_, ec);
		if (ec) {
			log().error("display.file_path: cannot create directory {}: {}", path_, ec.message());
			return -EIO;
		}
		/* Preallocated: the per-frame path only formats into it. */
		name_.resize(path_.size() + 32);
		return 0;
	}

	int present(const RgbaView &frame) noexcept override
	{
		cv::Mat rgba(frame.height, frame.width, CV_8UC4, const_cast<uint8_t *>(frame.rgba.data()));
		cv::cvtColor(rgba, bgr_, cv::COLOR_RGBA2BGR);
		if (video_) {
			writer_.write(bgr_);
			return 0;
		}
		int n = std::snprintf(name_.data(), name_.size(), "%s/frame-%06llu.png", path_.c_str(),
				      static_cast<unsigned long long>(index_++));
		(void)n;
		/* PNG encoding allocates inside OpenCV: the file sink is for headless use, not the kiosk path. */
		if (!cv::imwrite(name_.c_str(), bgr_, {cv::IMWRITE_PNG_COMPRESSION, 1}))
			return -EIO;
		return 0;
	}

private:
	std::string path_;
	int fps_;
	bool video_ = false;
	cv::VideoWriter writer_;
	cv::Mat bgr_;
	std::string name_;
	uint64_t index_ = 0;
};

class NullDisplay : public Display
{
public:
	std::string_view name() const override { return "none"; }
	int configure(int, int) override { return 0; }
	int present(const RgbaView &) noexcept override { return 0; }
};

} /* namespace */

std::unique_ptr<Display> createFileDisplay(const std::string &path, int fps)
{
	return std::make_unique<FileDisplay>(path, fps);
}

std::unique_ptr<Display> createNullDisplay()
{
	return std::make_unique<NullDisplay>();
}

} /* namespace facekiosk::appliance */
