#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace facekiosk::appliance {

using Rgb = std::array<uint8_t, 3>;

/**
 * \brief Allocation-free 2D drawing on a borrowed RGBA buffer (state screens, the built-in avatar).
 * Text is pre-rendered into a TextMask at configure time (OpenCV's Hershey font) and blitted per frame.
 */
class Canvas
{
public:
	Canvas(std::span<uint8_t> rgba, int width, int height) : px_(rgba), w_(width), h_(height) {}

	int width() const { return w_; }
	int height() const { return h_; }
	void clear(Rgb c);
	/** \brief Vertical gradient from `top` to `bottom`. */
	void gradient(Rgb top, Rgb bottom);
	void fillRect(int x, int y, int w, int h, Rgb c, float alpha = 1.0f);
	void fillEllipse(float cx, float cy, float rx, float ry, Rgb c, float alpha = 1.0f);
	void ring(float cx, float cy, float r, float thickness, Rgb c, float alpha = 1.0f);

private:
	void blend(int x, int y, Rgb c, float alpha)
	{
		uint8_t *p = px_.data() + (static_cast<size_t>(y) * w_ + x) * 4;
		for (int i = 0; i < 3; ++i)
			p[i] = static_cast<uint8_t>(p[i] + (c[i] - p[i]) * alpha);
		p[3] = 255;
	}
	friend class TextMask;
	std::span<uint8_t> px_;
	int w_, h_;
};

/** \brief One line of text as an 8-bit coverage mask, rendered once. */
class TextMask
{
public:
	TextMask() = default;
	/** \brief Render `text` at `scale` (Hershey simplex; ~22 px tall at scale 1). \context configure time: allocates */
	static TextMask render(const char *text, double scale, int thickness);
	int width() const { return w_; }
	int height() const { return h_; }
	/** \brief Draw centred horizontally at row `y` (top), or at `x` when x >= 0. */
	void draw(Canvas &canvas, int y, Rgb c, int x = -1, float alpha = 1.0f) const;

private:
	std::vector<uint8_t> mask_;
	int w_ = 0, h_ = 0;
};

} /* namespace facekiosk::appliance */
