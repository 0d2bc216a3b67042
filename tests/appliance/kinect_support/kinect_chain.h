#pragma once

/*
 * The appliance's real chain for the tests and the soak: facekiosk-emulator (umockdev) replaying a
 * synthetic recording -> libusb -> KinectDevice -> FacePipeline -> GL avatars -> a display. The test
 * process re-runs itself as the emulator's COMMAND (the USB client must run under libumockdev-preload),
 * with the emulator at SCHED_FIFO so that host load does not slow the "hardware" down.
 */

#include <array>
#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "appliance/app.h"
#include "tests/appliance/support/e2e_helpers.h" /* quantile() */

namespace facekiosk::test {

/** \brief The recording tests/appliance/kinect_support/CMakeLists.txt renders at build time (two visitors). */
std::filesystem::path kinectChainRecording();
/** \brief build/bin/facekiosk-emulator. */
std::filesystem::path emulatorProgram();

/** \brief True in the process the emulator runs (the re-run test). */
bool underEmulator();

/*
 * SCHED_FIFO for the emulated camera: above the build host's other load, below the appliance's threads
 * (priority 10..12), so that the emulator's own work (about half a core) runs in the gaps of the frame path
 * instead of preempting it, as a real Kinect costs the host nothing.
 */
inline constexpr int kEmulatorPriority = 5;

/**
 * \brief Run this executable again as the emulator's COMMAND: `facekiosk-emulator --recording R --pace
 * --loop --faults FAULTS -- /proc/self/exe ARGS`, the emulator SCHED_FIFO `emulatorPriority` when allowed.
 * \return the exit status of the re-run (77: it skipped)
 */
int rerunUnderEmulator(const std::string &faults, const std::vector<std::string> &args, int emulatorPriority);

/**
 * \brief A fresh temporary directory removed when this goes out of scope, not at exit as makeTempDir()'s
 * are: the scratch space of one test is gone before the next starts.
 */
class ScratchDir
{
public:
	explicit ScratchDir(const std::string &tag);
	~ScratchDir();
	ScratchDir(const ScratchDir &) = delete;
	ScratchDir &operator=(const ScratchDir &) = delete;
	const std::filesystem::path &path() const { return path_; }

private:
	std::filesystem::path path_;
};

/** \brief An ExpressionSource wrapper whose process() can be made to stall (the watchdog test). */
class StallableExpression : public appliance::ExpressionSource
{
public:
	explicit StallableExpression(std::unique_ptr<appliance::ExpressionSource> inner) : inner_(std::move(inner)) {}
	int configure(int width, int height) override { return inner_->configure(width, height); }
	bool process(const appliance::SensorFrame &frame, appliance::PipelineResult *out) noexcept override;
	void selectNext() override { inner_->selectNext(); }
	void selectPrevious() override { inner_->selectPrevious(); }
	void restartLearning() override { inner_->restartLearning(); }
	void setStalled(bool stalled) { stalled_.store(stalled); }

private:
	std::unique_ptr<appliance::ExpressionSource> inner_;
	std::atomic<bool> stalled_{false};
};

/** \brief The real chain's components for `config` (camera.source = kinect), with the pipeline stallable. */
struct KinectChain {
	appliance::Components components;
	appliance::FrameSource *source = nullptr;
	StallableExpression *expression = nullptr;
};
KinectChain makeKinectChain(const appliance::Config &config);

/** \brief One truth row per (frame, person) of a synth recording's truth.csv: jawOpen and the head x. */
struct TruthRow {
	int frame = 0;
	int person = 0;
	float txM = 0;
	float jawOpen = 0;
};
std::vector<TruthRow> readTruth(const std::filesystem::path &csv);

/** \brief The recording frame a device timestamp belongs to (synth writes 2,000,000 ticks per frame at 30 fps). */
inline int recordingFrame(uint32_t deviceTimestamp)
{
	return static_cast<int>(deviceTimestamp / 2000000u);
}

/** \brief Pearson correlation; 0 when either side is constant. */
double correlation(const std::vector<double> &a, const std::vector<double> &b);

/** \brief This process's resident set size (kB), from /proc/self/status. */
double rssKb();

} /* namespace facekiosk::test */
