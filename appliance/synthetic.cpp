#include "appliance/synthetic.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <pthread.h>
#include <sched.h>

#include "appliance/canvas.h"

namespace facekiosk::appliance {

namespace {

constexpr uint8_t kMagic[3] = {'F', 'K', '1'};

constexpr std::size_t ch(std::string_view name)
{
	return *pipeline::blendshapeIndex(name);
}

/* Channel indices per eye, resolved at compile time: the render path looks nothing up by name. */
struct SideChannels {
	std::size_t blink, wide, lookOut, lookIn, lookDown, lookUp, browInner, browOuter, browDown;
};
constexpr SideChannels kSides[2] = {
	{ch("eyeBlink_R"), ch("eyeWide_R"), ch("eyeLookOut_R"), ch("eyeLookIn_R"), ch("eyeLookDown_R"),
	 ch("eyeLookUp_R"), ch("browInnerUp_R"), ch("browOuterUp_R"), ch("browDown_R")},
	{ch("eyeBlink_L"), ch("eyeWide_L"), ch("eyeLookOut_L"), ch("eyeLookIn_L"), ch("eyeLookDown_L"),
	 ch("eyeLookUp_L"), ch("browInnerUp_L"), ch("browOuterUp_L"), ch("browDown_L")},
};

float weightByte(float w)
{
	return std::clamp(w, 0.0f, 1.0f);
}

} /* namespace */

pipeline::BlendshapeWeights syntheticTruth(uint64_t sequence, int person)
{
	pipeline::BlendshapeWeights w{};
	double t = static_cast<double>(sequence) / 30.0;
	for (std::size_t i = 0; i < w.size(); ++i) {
		/* Each channel its own slow period and phase; most stay small, as on a real face. */
		double period = 2.0 + 0.37 * static_cast<double>((i * 7 + person * 3) % 11);
		double v = 0.5 + 0.5 * std::sin(2 * M_PI * t / period + 0.9 * static_cast<double>(i) + person);
		w[i] = static_cast<float>(i % 5 == 0 ? v : 0.3 * v);
	}
	return w;
}

SyntheticFrameSource::~SyntheticFrameSource()
{
	stop();
}

int SyntheticFrameSource::start(Mailbox<SensorFrame> *out, SourceEvents *events)
{
	if (!plugged_.load())
		return -ENODEV;
	stop();
	running_.store(true);
	thread_ = std::thread([this, out, events] { run(out, events); });
	return 0;
}

void SyntheticFrameSource::stop()
{
	running_.store(false);
	if (thread_.joinable())
		thread_.join();
}

void SyntheticFrameSource::run(Mailbox<SensorFrame> *out, SourceEvents *events)
{
	if (realtimePriority_ > 0) {
		sched_param sp{};
		sp.sched_priority = realtimePriority_;
		(void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); /* best effort, as for the real USB thread */
	}
	using Clock = std::chrono::steady_clock;
	auto period = std::chrono::nanoseconds(1000000000LL / fps_);
	auto next = Clock::now() + period;
	while (running_.load()) {
		std::this_thread::sleep_until(next);
		next += period;
		if (!plugged_.load()) {
			/* The device vanished: report once and end the USB thread, as the driver does on -ENODEV. */
			running_.store(false);
			events->deviceLost();
			return;
		}
		SensorFrame &f = out->back();
		uint64_t seq = ++sequence_;
		int people = std::clamp(people_.load(), 0, kMaxTracks);
		std::fill(f.rgb.begin(), f.rgb.end(), uint8_t{90});
		std::fill(f.depthMm.begin(), f.depthMm.end(), uint16_t{3000});
		uint8_t *row0 = f.rgb.data();
		row0[0] = kMagic[0];
		row0[1] = kMagic[1];
		row0[2] = kMagic[2];
		row0[3] = static_cast<uint8_t>(people);
		for (int p = 0; p < people; ++p) {
			row0[4 + p] = static_cast<uint8_t>(p + 1); /* track ids 1..N */
			pipeline::BlendshapeWeights w = syntheticTruth(seq, p);
			uint8_t *row = f.rgb.data() + static_cast<size_t>(1 + p) * f.width * 3;
			for (std::size_t i = 0; i < w.size(); ++i)
				row[i] = static_cast<uint8_t>(std::lround(weightByte(w[i]) * 255.0f));
			/* A head-sized disc of depth per person, side by side. */
			int cx = f.width * (p + 1) / (people + 1), cy = f.height / 2, r = 40;
			for (int y = cy - r; y < cy + r; ++y)
				for (int x = cx - r; x < cx + r; ++x)
					if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < r * r)
						f.depthMm[static_cast<size_t>(y) * f.width + x] = 1200;
		}
		f.sequence = seq;
		f.deviceTimestamp = static_cast<uint32_t>(seq * 2000000);
		f.capturedNs = nowNs();
		(void)out->publish();
		produced_.fetch_add(1);
	}
}

bool SyntheticExpressionSource::process(const SensorFrame &frame, PipelineResult *out) noexcept
{
	while (stalled_.load())
		std::this_thread::sleep_for(std::chrono::milliseconds(5));
	const uint8_t *row0 = frame.rgb.data();
	if (frame.rgb.size() < static_cast<size_t>(frame.width) * 3 * (1 + kMaxTracks) || row0[0] != kMagic[0] ||
	    row0[1] != kMagic[1] || row0[2] != kMagic[2]) {
		out->count = 0;
		out->selected = -1;
		return false;
	}
	int people = std::min<int>(row0[3], kMaxTracks);
	out->count = people;
	bool learning = learningFrames_ > 0;
	if (learningFrames_ > 0)
		learningFrames_--;
	for (int p = 0; p < people; ++p) {
		Track &t = out->tracks[p];
		t.id = row0[4 + p];
		const uint8_t *row = frame.rgb.data() + static_cast<size_t>(1 + p) * frame.width * 3;
		for (std::size_t i = 0; i < t.weights.size(); ++i)
			t.weights[i] = row[i] / 255.0f;
		t.headPositionM = {0.3f * (float(p + 1) / (people + 1) - 0.5f), 0.0f, 1.2f};
		t.headRotationRad = {0.2f * t.weights[25] - 0.2f * t.weights[27], 0.0f, 0.0f};
		t.learning = learning;
	}
	/* Selection like the real pipeline: keep the selected id while present, step through ids on request. */
	int index = -1;
	for (int p = 0; p < people; ++p) {
		if (out->tracks[p].id == selectedId_)
			index = p;
	}
	if (index < 0 && people > 0)
		index = 0;
	if (people > 0) {
		index = ((index + selectStep_) % people + people) % people;
		selectedId_ = out->tracks[index].id;
	} else {
		selectedId_ = -1;
	}
	selectStep_ = 0;
	out->selected = index;
	return true;
}

int BuiltinAvatarView::configure(int width, int height)
{
	width_ = width;
	height_ = height;
	return 0;
}

int BuiltinAvatarView::selectAvatar(int index)
{
	if (index < 0 || index >= avatarCount())
		return -EINVAL;
	selected_ = index;
	return 0;
}

int BuiltinAvatarView::render(const Track &track, std::span<uint8_t> rgba) noexcept
{
	static constexpr Rgb kSkins[] = {{240, 200, 160}, {120, 200, 140}, {150, 170, 250}, {250, 160, 200}};
	static constexpr Rgb kBacks[] = {{24, 30, 48}, {20, 40, 30}, {40, 24, 48}, {48, 36, 20}};
	Canvas c(rgba, width_, height_);
	int scheme = selected_ % 4;
	c.gradient(kBacks[scheme], {8, 8, 12});
	const auto &w = track.weights;
	auto W = [&](std::string_view n) { return w[ch(n)]; };
	float s = height_ / 480.0f;
	float cx = width_ / 2.0f + std::sin(track.headRotationRad[0]) * 80 * s;
	float cy = height_ * 0.5f + std::sin(track.headRotationRad[1]) * 60 * s;
	Rgb skin = kSkins[scheme];
	c.fillEllipse(cx, cy, 130 * s, 165 * s, skin);
	/* Eyes close with eyeBlink, widen with eyeWide; brows rise with browInnerUp/OuterUp, fall with browDown. */
	for (int side = 0; side < 2; ++side) {
		const SideChannels &k = kSides[side]; /* image left is the subject's right: the avatar is a mirror */
		float ex = cx + (side ? 48 : -48) * s, ey = cy - 35 * s;
		float open = std::clamp(1.0f - w[k.blink] + 0.5f * w[k.wide], 0.05f, 1.5f);
		c.fillEllipse(ex, ey, 24 * s, 16 * s * open, {250, 250, 250});
		float lookX = (w[k.lookOut] - w[k.lookIn]) * (side ? 1.f : -1.f) * 8 * s;
		c.fillEllipse(ex + lookX, ey + (w[k.lookDown] - w[k.lookUp]) * 6 * s, 9 * s,
			      std::min(9 * s, 16 * s * open), {40, 40, 60});
		float brow = (w[k.browInner] + w[k.browOuter] - w[k.browDown]) * 18 * s;
		c.fillRect(int(ex - 26 * s), int(ey - 34 * s - brow), int(52 * s), int(8 * s), {70, 50, 40});
	}
	/* Mouth: opens with jawOpen, widens with smiles and stretch, narrows with pucker/funnel. */
	float smile = 0.5f * (W("mouthSmile_L") + W("mouthSmile_R"));
	float width = (50 + 30 * smile + 15 * 0.5f * (W("mouthStretch_L") + W("mouthStretch_R")) -
		       25 * std::max(W("mouthPucker"), W("mouthFunnel"))) * s;
	float open = (4 + 45 * W("jawOpen")) * s;
	float my = cy + 75 * s + 10 * W("jawOpen") * s;
	c.fillEllipse(cx, my, width, open + 4 * s, {160, 60, 70});
	c.fillEllipse(cx, my, width * 0.85f, open, {60, 20, 30});
	c.fillEllipse(cx - width, my - 8 * smile * s, 6 * s, 6 * s, {160, 60, 70});
	c.fillEllipse(cx + width, my - 8 * smile * s, 6 * s, 6 * s, {160, 60, 70});
	if (track.learning)
		c.fillEllipse(width_ - 24 * s, 24 * s, 8 * s, 8 * s, {255, 190, 60});
	return 0;
}

} /* namespace facekiosk::appliance */
