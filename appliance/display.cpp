#include "appliance/display.h"

#include <cstdlib>

#include "appliance/config.h"
#include "appliance/log.h"

namespace facekiosk::appliance {

std::unique_ptr<Display> createDisplay(const Config &config)
{
	const Config::Display &d = config.display;
	const std::string &b = d.backend;
	if (b == "file")
		return createFileDisplay(d.filePath, d.fps);
	if (b == "none")
		return createNullDisplay();
	if (b == "window")
		return createWindowDisplay(d.fps);
	std::unique_ptr<Display> display;
	if (b == "drm" || b == "auto") {
		bool desktop = std::getenv("DISPLAY") || std::getenv("WAYLAND_DISPLAY");
		if (b == "auto" && desktop)
			return createWindowDisplay(d.fps);
		display = createDrmDisplay(b == "drm" ? d.device : std::string());
		if (display)
			return display;
		log().info("display: no DRM/KMS dumb buffers, trying fbdev");
	}
	display = createFbdevDisplay(b == "fbdev" ? d.device : std::string());
	if (!display)
		log().error("display.backend: \"{}\": no display device found (DRM, fbdev{})", b,
			    b == "auto" ? ", window" : "");
	return display;
}

} /* namespace facekiosk::appliance */
