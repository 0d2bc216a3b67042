/* The development window (SDL2), used when $DISPLAY or $WAYLAND_DISPLAY exists. */
#include <SDL2/SDL.h>
#include <cerrno>

#include "appliance/display.h"
#include "appliance/log.h"

namespace facekiosk::appliance {

namespace {

class WindowDisplay : public Display
{
public:
	~WindowDisplay() override
	{
		if (texture_)
			SDL_DestroyTexture(texture_);
		if (renderer_)
			SDL_DestroyRenderer(renderer_);
		if (window_)
			SDL_DestroyWindow(window_);
		if (initialised_)
			SDL_QuitSubSystem(SDL_INIT_VIDEO);
	}

	std::string_view name() const override { return "window"; }

	/* SDL windows belong to the thread that creates them: this runs on the render/present thread. */
	int configure(int width, int height) override
	{
		if (SDL_InitSubSystem(SDL_INIT_VIDEO) < 0) {
			log().error("display: cannot initialise SDL video: {}", SDL_GetError());
			return -ENODEV;
		}
		initialised_ = true;
		window_ = SDL_CreateWindow("facekiosk", SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED, width, height,
					   SDL_WINDOW_RESIZABLE);
		if (!window_) {
			log().error("display: cannot create a window: {}", SDL_GetError());
			return -ENODEV;
		}
		renderer_ = SDL_CreateRenderer(window_, -1, 0);
		if (!renderer_)
			renderer_ = SDL_CreateRenderer(window_, -1, SDL_RENDERER_SOFTWARE);
		if (!renderer_) {
			log().error("display: cannot create an SDL renderer: {}", SDL_GetError());
			return -ENODEV;
		}
		texture_ = SDL_CreateTexture(renderer_, SDL_PIXELFORMAT_ABGR8888, SDL_TEXTUREACCESS_STREAMING, width,
					     height);
		if (!texture_) {
			log().error("display: cannot create an SDL texture: {}", SDL_GetError());
			return -ENOMEM;
		}
		return 0;
	}

	int present(const RgbaView &frame) noexcept override
	{
		SDL_Event ev;
		while (SDL_PollEvent(&ev)) {
			if (ev.type == SDL_QUIT)
				closeRequested_ = true;
		}
		/* ABGR8888 is R,G,B,A in memory on little-endian: our RGBA bytes as they are. */
		if (SDL_UpdateTexture(texture_, nullptr, frame.rgba.data(), frame.width * 4) < 0)
			return -EIO;
		SDL_RenderClear(renderer_);
		SDL_RenderCopy(renderer_, texture_, nullptr, nullptr);
		SDL_RenderPresent(renderer_);
		return 0;
	}

	bool closeRequested() const override { return closeRequested_; }

private:
	bool initialised_ = false;
	bool closeRequested_ = false;
	SDL_Window *window_ = nullptr;
	SDL_Renderer *renderer_ = nullptr;
	SDL_Texture *texture_ = nullptr;
};

} /* namespace */

std::unique_ptr<Display> createWindowDisplay(int)
{
	return std::make_unique<WindowDisplay>();
}

} /* namespace facekiosk::appliance */
