#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace facekiosk::appliance {

struct Config;

/** \brief A borrowed RGBA image, top row first, 4 bytes per pixel. */
struct RgbaView {
	std::span<const uint8_t> rgba;
	int width = 0;
	int height = 0;
};

/**
 * \brief Where presented frames go: DRM/KMS dumb buffers (full screen, the kiosk), fbdev (fallback), an SDL2
 * window (development), a file sink (PNG sequence or video; headless use and tests) or nothing.
 * \context configure() and present() on the render/present thread
 */
class Display
{
public:
	virtual ~Display() = default;
	virtual std::string_view name() const = 0;
	/** \brief Allocate for frames of this size (scan-out may scale). \return 0 or -errno */
	[[nodiscard]] virtual int configure(int width, int height) = 0;
	/** \brief Show one frame; may block for vsync. \return 0 or -errno */
	[[nodiscard]] virtual int present(const RgbaView &frame) noexcept = 0;
	/** \brief A window was closed by its user (development only). */
	virtual bool closeRequested() const { return false; }
};

/**
 * \brief The display of display.backend: "auto" picks a window when $DISPLAY or $WAYLAND_DISPLAY exists,
 * else DRM/KMS, else fbdev, else nothing can show: nullptr. \return nullptr on error, logged
 */
std::unique_ptr<Display> createDisplay(const Config &config);

/** \brief The file sink: `path` is a directory (frame-NNNNNN.png) or a .avi/.mp4/.mkv video file. */
std::unique_ptr<Display> createFileDisplay(const std::string &path, int fps);
/** \brief Discards frames (benchmarks, tests). */
std::unique_ptr<Display> createNullDisplay();
std::unique_ptr<Display> createDrmDisplay(const std::string &device);
std::unique_ptr<Display> createFbdevDisplay(const std::string &device);
std::unique_ptr<Display> createWindowDisplay(int fps);

} /* namespace facekiosk::appliance */
