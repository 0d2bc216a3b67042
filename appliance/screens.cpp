#include "appliance/screens.h"

#include <cmath>

namespace facekiosk::appliance {

namespace {

constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kAccent{255, 190, 60};
constexpr Rgb kSoft{170, 190, 220};

double seconds(int64_t ns)
{
	return static_cast<double>(ns) * 1e-9;
}

} /* namespace */

void ScreenPainter::configure(int width, int height, std::span<const std::string> avatarNames)
{
	width_ = width;
	height_ = height;
	scale_ = static_cast<float>(height) / 480.0f;
	double s = scale_;
	startingTitle_ = TextMask::render("facekiosk", 1.6 * s, std::max(1, int(3 * s)));
	startingSub_ = TextMask::render("starting up...", 0.8 * s, std::max(1, int(2 * s)));
	noCameraTitle_ = TextMask::render("Please connect the camera", 1.0 * s, std::max(1, int(2 * s)));
	noCameraSub1_ = TextMask::render("Plug in the Kinect's USB cable and its power supply.", 0.55 * s, 1);
	noCameraSub2_ = TextMask::render("Looking for it - this screen goes away by itself.", 0.55 * s, 1);
	attractTitle_ = TextMask::render("Come closer!", 1.5 * s, std::max(1, int(3 * s)));
	attractSub_ = TextMask::render("Step in front of the screen and make a face", 0.7 * s, std::max(1, int(2 * s)));
	switchPerson_ = TextMask::render("Following the next visitor", 0.8 * s, std::max(1, int(2 * s)));
	switchAvatar_.clear();
	for (const std::string &n : avatarNames)
		switchAvatar_.push_back(TextMask::render(("Avatar: " + n).c_str(), 0.8 * s, std::max(1, int(2 * s))));
}

void ScreenPainter::spinner(Canvas &c, float cx, float cy, float r, int64_t nowNs, Rgb colour) const
{
	/* Eight dots, one bright dot running round once per second. */
	double t = seconds(nowNs);
	for (int i = 0; i < 8; ++i) {
		double a = i * M_PI / 4;
		double phase = std::fmod(t * 8.0 - i + 800.0, 8.0);
		float alpha = static_cast<float>(0.25 + 0.75 * std::max(0.0, 1.0 - phase / 4.0));
		c.fillEllipse(cx + r * float(std::cos(a)), cy + r * float(std::sin(a)), r * 0.18f, r * 0.18f, colour, alpha);
	}
}

void ScreenPainter::paintStarting(Canvas &c, int64_t nowNs) const
{
	c.gradient({20, 24, 40}, {8, 10, 18});
	startingTitle_.draw(c, int(height_ * 0.30f), kWhite);
	startingSub_.draw(c, int(height_ * 0.45f), kSoft);
	spinner(c, width_ / 2.0f, height_ * 0.70f, 30 * scale_, nowNs, kAccent);
}

void ScreenPainter::paintNoCamera(Canvas &c, int64_t nowNs) const
{
	c.gradient({40, 26, 22}, {14, 10, 10});
	/* A simple camera: body, lens, a cable that wiggles towards a plug. */
	float cx = width_ / 2.0f, cy = height_ * 0.30f, s = scale_;
	c.fillRect(int(cx - 90 * s), int(cy - 18 * s), int(180 * s), int(36 * s), {60, 60, 66});
	c.fillEllipse(cx - 45 * s, cy, 12 * s, 12 * s, {30, 30, 34});
	c.fillEllipse(cx + 45 * s, cy, 12 * s, 12 * s, {30, 30, 34});
	c.fillEllipse(cx, cy, 8 * s, 8 * s, {200, 60, 50});
	c.fillRect(int(cx - 10 * s), int(cy + 18 * s), int(20 * s), int(20 * s), {60, 60, 66});
	double t = seconds(nowNs);
	float gap = float(20 + 14 * std::sin(t * 3.0)) * s;
	c.fillRect(int(cx - 3 * s), int(cy + 38 * s), int(6 * s), int(30 * s), {120, 120, 130});
	c.fillRect(int(cx - 12 * s), int(cy + 68 * s + gap), int(24 * s), int(16 * s), kAccent);
	noCameraTitle_.draw(c, int(height_ * 0.62f), kWhite);
	noCameraSub1_.draw(c, int(height_ * 0.74f), kSoft);
	noCameraSub2_.draw(c, int(height_ * 0.80f), kSoft);
	spinner(c, width_ / 2.0f, height_ * 0.92f, 14 * scale_, nowNs, kAccent);
}

void ScreenPainter::paintAttract(Canvas &c, int64_t nowNs) const
{
	c.gradient({16, 34, 60}, {6, 12, 24});
	double t = seconds(nowNs);
	float cx = width_ / 2.0f, cy = height_ * 0.42f;
	/* Rings pulling inwards: "come closer". */
	for (int i = 0; i < 4; ++i) {
		double phase = std::fmod(t * 0.6 + i * 0.25, 1.0);
		float r = float(1.0 - phase) * height_ * 0.45f;
		c.ring(cx, cy, r, 4 * scale_, kSoft, float(phase) * 0.6f);
	}
	/* A friendly face that blinks every few seconds. */
	float s = scale_;
	bool blink = std::fmod(t, 3.5) < 0.15;
	c.fillEllipse(cx, cy, 70 * s, 85 * s, {240, 200, 160});
	c.fillEllipse(cx - 25 * s, cy - 15 * s, 9 * s, blink ? 1.5f * s : 11 * s, {40, 40, 50});
	c.fillEllipse(cx + 25 * s, cy - 15 * s, 9 * s, blink ? 1.5f * s : 11 * s, {40, 40, 50});
	float smile = float(6 + 4 * std::sin(t * 2.0)) * s;
	c.fillEllipse(cx, cy + 35 * s, 28 * s, smile, {150, 50, 60});
	attractTitle_.draw(c, int(height_ * 0.70f), kWhite);
	attractSub_.draw(c, int(height_ * 0.84f), kAccent);
}

void ScreenPainter::paintSwitching(Canvas &c, bool avatarChange, int avatarIndex, float progress) const
{
	float alpha = 0.75f * (1.0f - progress * progress);
	int barH = int(60 * scale_);
	c.fillRect(0, height_ - barH, width_, barH, {10, 10, 20}, alpha);
	const TextMask *t = &switchPerson_;
	if (avatarChange && avatarIndex >= 0 && avatarIndex < static_cast<int>(switchAvatar_.size()))
		t = &switchAvatar_[avatarIndex];
	t->draw(c, height_ - barH + (barH - t->height()) / 2, kAccent, -1, std::min(1.0f, alpha * 1.4f));
}

void ScreenPainter::setStatusLines(std::span<const std::string> lines)
{
	status_.clear();
	for (const std::string &l : lines)
		status_.push_back(TextMask::render(l.c_str(), 0.55 * scale_, 1));
}

void ScreenPainter::paintStatus(Canvas &c) const
{
	int lineH = int(24 * scale_);
	int h = lineH * static_cast<int>(status_.size()) + lineH;
	int x = int(16 * scale_), y = int(16 * scale_);
	c.fillRect(x, y, width_ - 2 * x, h, {0, 0, 0}, 0.7f);
	for (std::size_t i = 0; i < status_.size(); ++i)
		status_[i].draw(c, y + lineH / 2 + int(i) * lineH, kWhite, x + lineH / 2);
}

} /* namespace facekiosk::appliance */
