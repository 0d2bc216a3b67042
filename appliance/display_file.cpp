/* The file sink and the null sink: headless use, the demo without a screen, and tests. */
#include <array>
#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>
#include <vector>

#include "appliance/display.h"
#include "appliance/log.h"

namespace facekiosk::appliance {

namespace {

/*
 * Encoding a frame (MJPG, MPEG-4 or PNG) takes milliseconds and varies with load, so it happens on the sink's
 * own writer thread: present() only copies the frame into one of a few preallocated slots, like handing a
 * buffer to a display controller. The frame's presentation time is that hand-over, and the render/present
 * thread keeps its fixed latency. A writer that falls behind by every slot loses frames from the file (counted
 * and logged), never from the screen path.
 */
class FileDisplay : public Display
{
public:
	FileDisplay(std::string path, int fps) : path_(std::move(path)), fps_(fps) {}

	~FileDisplay() override
	{
		if (writerThread_.joinable()) {
			{
				std::lock_guard lock(mutex_);
				stopping_ = true; /* the writer empties the queue first: no presented frame is lost */
			}
			wake_.notify_one();
			writerThread_.join();
		}
		if (video_)
			writer_.release();
		if (droppedFrames_)
			log().warn("display.file_path: {} frames were not written to {}: the writer fell behind",
				   droppedFrames_, path_);
	}

	std::string_view name() const override { return "file"; }

	int configure(int width, int height) override
	{
		namespace fs = std::filesystem;
		if (writerThread_.joinable())
			return -EBUSY;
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
		} else {
			std::error_code ec;
			fs::create_directories(path_, ec);
			if (ec) {
				log().error("display.file_path: cannot create directory {}: {}", path_, ec.message());
				return -EIO;
			}
			name_.resize(path_.size() + 32);
		}
		width_ = width;
		height_ = height;
		for (auto &slot : slots_)
			slot.assign(static_cast<size_t>(width) * height * 4, 0);
		writerThread_ = std::thread([this] { writerLoop(); });
		return 0;
	}

	int present(const RgbaView &frame) noexcept override
	{
		if (frame.width != width_ || frame.height != height_ || frame.rgba.size() < slots_[0].size())
			return -EINVAL;
		if (writeFailed_.load(std::memory_order_relaxed))
			return -EIO;
		std::unique_lock lock(mutex_);
		if (queued_ == kSlots) {
			droppedFrames_++;
			return 0; /* shown (handed over) but not written: counted, reported at the end */
		}
		auto &slot = slots_[(head_ + queued_) % kSlots];
		/* The writer never touches a slot that is not queued, so the copy needs no lock; holding it is
		 * simpler and costs only the memcpy. */
		std::memcpy(slot.data(), frame.rgba.data(), slot.size());
		queued_++;
		lock.unlock();
		wake_.notify_one();
		return 0;
	}

private:
	static constexpr int kSlots = 4;

	void writerLoop()
	{
		std::unique_lock lock(mutex_);
		for (;;) {
			wake_.wait(lock, [this] { return queued_ > 0 || stopping_; });
			if (queued_ == 0)
				return; /* stopping and drained */
			const auto &slot = slots_[head_];
			lock.unlock();
			int ret = writeOne(slot);
			lock.lock();
			head_ = (head_ + 1) % kSlots;
			queued_--;
			if (ret < 0) {
				writeFailed_.store(true, std::memory_order_relaxed);
				queued_ = 0;
				return;
			}
		}
	}

	int writeOne(const std::vector<uint8_t> &rgbaFrame)
	{
		cv::Mat rgba(height_, width_, CV_8UC4, const_cast<uint8_t *>(rgbaFrame.data()));
		cv::cvtColor(rgba, bgr_, cv::COLOR_RGBA2BGR);
		if (video_) {
			writer_.write(bgr_);
			return 0;
		}
		std::snprintf(name_.data(), name_.size(), "%s/frame-%06llu.png", path_.c_str(),
			      static_cast<unsigned long long>(index_++));
		/* PNG encoding allocates inside OpenCV: this is the writer thread, not the frame path. */
		if (!cv::imwrite(name_.c_str(), bgr_, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
			log().error("display.file_path: cannot write {}: stopping the file sink", name_.c_str());
			return -EIO;
		}
		return 0;
	}

	std::string path_;
	int fps_;
	int width_ = 0, height_ = 0;
	bool video_ = false;
	cv::VideoWriter writer_; /* writer thread only, after configure() */
	cv::Mat bgr_;            /* writer thread only */
	std::string name_;       /* writer thread only */
	uint64_t index_ = 0;     /* writer thread only */

	std::array<std::vector<uint8_t>, kSlots> slots_;
	std::mutex mutex_;
	std::condition_variable wake_;
	int head_ = 0, queued_ = 0; /* the oldest queued slot and how many are queued; under mutex_ */
	bool stopping_ = false;     /* under mutex_ */
	uint64_t droppedFrames_ = 0; /* under mutex_ */
	std::atomic<bool> writeFailed_{false};
	std::thread writerThread_;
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
