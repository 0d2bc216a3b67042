#include "appliance/canvas.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace facekiosk::appliance {

void Canvas::clear(Rgb c)
{
	for (int i = 0; i < w_ * h_; ++i) {
		uint8_t *p = px_.data() + static_cast<size_t>(i) * 4;
		p[0] = c[0];
		p[1] = c[1];
		p[2] = c[2];
		p[3] = 255;
	}
}

void Canvas::gradient(Rgb top, Rgb bottom)
{
	for (int y = 0; y < h_; ++y) {
		float t = h_ > 1 ? float(y) / (h_ - 1) : 0.0f;
		Rgb c{};
		for (int i = 0; i < 3; ++i)
			c[i] = static_cast<uint8_t>(top[i] + (bottom[i] - top[i]) * t);
		uint8_t *row = px_.data() + static_cast<size_t>(y) * w_ * 4;
		for (int x = 0; x < w_; ++x) {
			row[x * 4 + 0] = c[0];
			row[x * 4 + 1] = c[1];
			row[x * 4 + 2] = c[2];
			row[x * 4 + 3] = 255;
		}
	}
}

void Canvas::fillRect(int x, int y, int w, int h, Rgb c, float alpha)
{
	int x0 = std::max(0, x), y0 = std::max(0, y);
	int x1 = std::min(w_, x + w), y1 = std::min(h_, y + h);
	for (int yy = y0; yy < y1; ++yy)
		for (int xx = x0; xx < x1; ++xx)
			blend(xx, yy, c, alpha);
}

void Canvas::fillEllipse(float cx, float cy, float rx, float ry, Rgb c, float alpha)
{
	if (rx <= 0 || ry <= 0)
		return;
	int y0 = std::max(0, static_cast<int>(std::floor(cy - ry)));
	int y1 = std::min(h_ - 1, static_cast<int>(std::ceil(cy + ry)));
	for (int y = y0; y <= y1; ++y) {
		float dy = (y + 0.5f - cy) / ry;
		if (dy * dy > 1.0f)
			continue;
		float half = rx * std::sqrt(1.0f - dy * dy);
		int x0 = std::max(0, static_cast<int>(std::lround(cx - half)));
		int x1 = std::min(w_ - 1, static_cast<int>(std::lround(cx + half)) - 1);
		for (int x = x0; x <= x1; ++x)
			blend(x, y, c, alpha);
	}
}

void Canvas::ring(float cx, float cy, float r, float thickness, Rgb c, float alpha)
{
	float outer = r + thickness / 2, inner = std::max(0.0f, r - thickness / 2);
	int y0 = std::max(0, static_cast<int>(cy - outer)), y1 = std::min(h_ - 1, static_cast<int>(cy + outer) + 1);
	int x0 = std::max(0, static_cast<int>(cx - outer)), x1 = std::min(w_ - 1, static_cast<int>(cx + outer) + 1);
	for (int y = y0; y <= y1; ++y) {
		for (int x = x0; x <= x1; ++x) {
			float dx = x + 0.5f - cx, dy = y + 0.5f - cy;
			float d2 = dx * dx + dy * dy;
			if (d2 <= outer * outer && d2 >= inner * inner)
				blend(x, y, c, alpha);
		}
	}
}

TextMask TextMask::render(const char *text, double scale, int thickness)
{
	TextMask t;
	int baseline = 0;
	cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, scale, thickness, &baseline);
	t.w_ = size.width + 2 * thickness + 2;
	t.h_ = size.height + baseline + 2 * thickness + 2;
	cv::Mat m = cv::Mat::zeros(t.h_, t.w_, CV_8UC1);
	cv::putText(m, text, cv::Point(thickness + 1, size.height + thickness + 1), cv::FONT_HERSHEY_SIMPLEX, scale,
		    cv::Scalar(255), thickness, cv::LINE_AA);
	t.mask_.assign(m.data, m.data + m.total());
	return t;
}

void TextMask::draw(Canvas &canvas, int y, Rgb c, int x, float alpha) const
{
	if (x < 0)
		x = (canvas.width() - w_) / 2;
	for (int yy = 0; yy < h_; ++yy) {
		int cy = y + yy;
		if (cy < 0 || cy >= canvas.height())
			continue;
		for (int xx = 0; xx < w_; ++xx) {
			int cx = x + xx;
			uint8_t a = mask_[static_cast<size_t>(yy) * w_ + xx];
			if (a && cx >= 0 && cx < canvas.width())
				canvas.blend(cx, cy, c, alpha * a / 255.0f);
		}
	}
}

} /* namespace facekiosk::appliance */
