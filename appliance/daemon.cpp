#include "appliance/daemon.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "appliance/app.h"
#include "appliance/log.h"
#include "appliance/synthetic.h"
#include "appliance/wiring.h"

namespace facekiosk::appliance {

namespace {

/* --display SPEC: auto, window, none, drm[:DEVICE], fbdev[:DEVICE], file:PATH. */
int displayOverrides(const std::string &spec, std::vector<std::string> *overrides)
{
	std::string kind = spec.substr(0, spec.find(':'));
	std::string arg = spec.find(':') == std::string::npos ? "" : spec.substr(spec.find(':') + 1);
	if (kind == "file") {
		if (arg.empty())
			return -1;
		overrides->push_back("display.file_path=" + arg);
	} else if (kind == "drm" || kind == "fbdev") {
		overrides->push_back("display.device=" + arg);
	} else if (!arg.empty() || (kind != "auto" && kind != "window" && kind != "none")) {
		return -1;
	}
	overrides->push_back("display.backend=" + kind);
	return 0;
}

int buildComponents(const Config &config, Components *c)
{
	if (config.camera.source == "synthetic") {
		c->source = std::make_unique<SyntheticFrameSource>(30, threadPriority(config, ThreadRole::Usb));
		c->expression = std::make_unique<SyntheticExpressionSource>();
	} else {
		c->source = createKinectFrameSource(config);
		c->expression = createFaceExpressionSource(config);
	}
	c->avatar = createAvatarView(config);
	c->display = createDisplay(config);
	if (!c->display)
		return -ENODEV;
	const Config::Buttons &b = config.buttons;
	ButtonLineNames names{b.nextPerson, b.previousPerson, b.nextAvatar, b.restartLearning};
	if (b.backend == "fake") {
		c->buttons = FakeLineSource::createFifo(b.fakePath, names);
		if (!c->buttons)
			return -EIO;
	} else if (b.backend == "gpiod") {
#if FACEKIOSK_HAVE_GPIOD
		c->buttons = createGpiodLineSource(b.chip, names, b.activeLow);
#endif
		/* Documented fallback: the kiosk still shows the avatar without its buttons. */
		if (!c->buttons)
			log().warn("buttons: no GPIO buttons ({}), running without them", b.chip);
	}
	return 0;
}

} /* namespace */

int runDaemon(int argc, char **argv)
{
	CLI::App cli{"facekioskd: the facekiosk appliance (Kinect -> face pipeline -> avatar -> display)"};
	std::string configPath(kDefaultConfigPath);
	std::vector<std::string> sets;
	std::string display, screenshots, demo;
	int64_t frames = -1;
	int duration = -1;
	bool check = false, printConfig = false;
	auto *configOpt = cli.add_option("-c,--config", configPath, "configuration file")->capture_default_str();
	cli.add_option("--set", sets, "override one key: section.key=value (repeatable)");
	cli.add_option("--display", display, "auto, window, none, drm[:DEV], fbdev[:DEV] or file:PATH (.avi/.mp4/.mkv or a directory of PNGs)");
	cli.add_option("--frames", frames, "stop after N presented frames");
	cli.add_option("--duration", duration, "stop after S seconds");
	cli.add_flag("--check", check, "validate the configuration and exit");
	cli.add_flag("--print-config", printConfig, "print the effective configuration as TOML and exit");
	cli.add_option("--screenshots", screenshots, "write a PNG of every screen state into DIR and exit");
	cli.add_option("--demo", demo, "the demo: built-in synthetic camera, a window if a display exists, else this video file")
		->expected(0, 1)->default_str("facekiosk-demo.avi");
	try {
		cli.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return cli.exit(e) == 0 ? 0 : 2;
	}

	std::vector<std::string> overrides;
	bool demoMode = cli.count("--demo") > 0;
	if (demoMode) {
		if (demo.empty())
			demo = "facekiosk-demo.avi";
		/* The embedded default: the synthetic camera (no hardware), the default GL avatar "ada". With
		 * --set camera.source=kinect it runs on the emulated Kinect replaying the synthetic demo
		 * recording, whose depth is already registered to colour. */
		overrides = {"camera.source=synthetic", "camera.depth_registered=true", "buttons.backend=none",
			     "metrics.textfile=", "runtime.duration_s=10", "avatar.names=ada,pip,builtin",
			     "avatar.initial=ada"};
		bool desktop = std::getenv("DISPLAY") || std::getenv("WAYLAND_DISPLAY");
		if (desktop)
			overrides.push_back("display.backend=window");
		else {
			overrides.push_back("display.backend=file");
			overrides.push_back("display.file_path=" + demo);
		}
	}
	overrides.insert(overrides.end(), sets.begin(), sets.end());
	if (!display.empty() && displayOverrides(display, &overrides) < 0) {
		std::fprintf(stderr, "facekioskd: --display %s: expected auto, window, none, drm[:DEV], fbdev[:DEV] or file:PATH\n",
			     display.c_str());
		return 2;
	}
	if (frames >= 0)
		overrides.push_back("runtime.frames=" + std::to_string(frames));
	if (duration >= 0)
		overrides.push_back("runtime.duration_s=" + std::to_string(duration));

	Config config;
	std::string error;
	const std::vector<std::string> embedded = embeddedAvatarNames();
	if (loadConfig(configPath, configOpt->count() > 0, overrides, &config, &error, embedded) < 0) {
		std::fprintf(stderr, "facekioskd: %s\n", error.c_str());
		return 2;
	}
	spdlog::level::level_enum level = spdlog::level::from_str(config.runtime.logLevel);
	log().set_level(level);
	if (printConfig) {
		std::string section;
		for (const KeyInfo &k : configKeys()) {
			std::string s(k.name.substr(0, k.name.find('.')));
			if (s != section)
				std::printf("%s[%s]\n", section.empty() ? "" : "\n", s.c_str());
			section = s;
			std::printf("%s = %s\n", std::string(k.name.substr(k.name.find('.') + 1)).c_str(),
				    configValueText(config, k.name)->c_str());
		}
		return 0;
	}
	if (check) {
		std::printf("configuration OK\n");
		return 0;
	}
	if (!screenshots.empty()) {
		int ret = App::writeScreenshots(config, screenshots);
		if (ret < 0) {
			std::fprintf(stderr, "facekioskd: cannot write screenshots into %s\n", screenshots.c_str());
			return 1;
		}
		return 0;
	}

	Components components;
	if (buildComponents(config, &components) < 0)
		return 2;
	std::unique_ptr<App> app = App::create(config, std::move(components));
	if (!app)
		return 1;
	if (config.display.backend == "file")
		std::printf("facekioskd: writing the avatar frames to %s\n", config.display.filePath.c_str());
	std::fflush(stdout);
	int status = app->run();
	if (demoMode && config.display.backend == "file")
		std::printf("demo video: %s\n", std::filesystem::absolute(config.display.filePath).c_str());
	log().info("Stopped after {} frames", app->presentedFrames());
	return status;
}

} /* namespace facekiosk::appliance */
