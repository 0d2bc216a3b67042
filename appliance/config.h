#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace facekiosk::appliance {

/**
 * \brief The whole appliance configuration: one TOML file (config/facekiosk.toml documents every key with
 * its default; docs/configuration.md is the reference). The defaults below are the documented ones.
 */
struct Config {
	struct Camera {
		std::string source = "kinect";   /* "kinect", "synthetic" (built-in test pattern) */
		int retryIntervalMs = 1000;      /* no-camera retry period */
		bool led = true;                 /* the Kinect LED shows the state */
		bool tiltFollow = false;         /* tilt the motor to keep the selected head centred */
		int tiltMaxDegrees = 15;
		bool depthRegistered = false;    /* the depth on the wire is already aligned to colour (synthetic recordings) */
	} camera;
	struct Pipeline {
		int maxPeople = 4;
		int attractAfterMs = 2000;       /* nobody seen this long: attract screen */
		int switchingMs = 600;           /* how long the switching screen shows */
	} pipeline;
	struct Avatar {
		std::string directory = "/usr/share/facekiosk/avatars";
		std::vector<std::string> names = {"ada", "pip", "builtin"}; /* the 3D avatars first */
		std::string initial;             /* shown at start; empty: the first of names */
	} avatar;
	struct Display {
		std::string backend = "auto";    /* auto, drm, fbdev, window, file, none */
		std::string device;              /* drm card / fb device; empty: the first one */
		std::string filePath;            /* file backend: a directory (PNG sequence) or a .avi/.mp4/.mkv file */
		int width = 640;
		int height = 480;
		int fps = 30;
		bool mirror = true;
		int statusOverlayS = 10;
	} display;
	struct Buttons {
		std::string backend = "gpiod";   /* gpiod, fake, none */
		std::string chip = "gpiochip0";
		std::string nextPerson = "FACEKIOSK_NEXT_PERSON";
		std::string previousPerson = "FACEKIOSK_PREVIOUS_PERSON";
		std::string nextAvatar = "FACEKIOSK_NEXT_AVATAR";
		std::string restartLearning = "FACEKIOSK_RESTART_LEARNING";
		bool activeLow = true;
		int debounceMs = 30;
		int longPressMs = 3000;
		std::string fakePath;            /* fake backend: a FIFO carrying "<line> <0|1>" records */
	} buttons;
	struct Metrics {
		std::string textfile = "/var/lib/prometheus/node-exporter/facekiosk.prom";
		int intervalS = 10;
	} metrics;
	struct Runtime {
		int64_t frames = 0;              /* stop after this many presented frames; 0: run forever */
		int durationS = 0;               /* stop after this many seconds; 0: run forever */
		std::string logLevel = "info";
		std::string frameLog;            /* CSV of per-frame timestamps written at exit; empty: none */
		int realtimePriority = 0;        /* SCHED_FIFO base priority of the frame path (threadPriority()); 0: off */
		int presentLatencyMs = 30;       /* present a frame this long after its capture (fixed latency); 0: when drawn */
	} runtime;
};

/** \brief The value kinds a key can have. */
enum class KeyKind { Bool, Int, String, StringList };

/** \brief One documented key: its dotted name, kind, and range or choices. */
struct KeyInfo {
	std::string_view name;
	KeyKind kind;
	int64_t min;
	int64_t max;
	std::span<const std::string_view> choices; /* empty: any string */
};

/** \brief Every key the configuration accepts, in documentation order. */
std::span<const KeyInfo> configKeys();

/** \brief The current value of `key` in `config` as TOML text (e.g. `30`, `"auto"`, `["builtin"]`). */
std::optional<std::string> configValueText(const Config &config, std::string_view key);

/**
 * \brief Parse TOML text over `config` (which holds the defaults). Keys absent from the text keep their value.
 * \param sourceName used in the error message ("facekiosk.toml")
 * \param error receives ONE line naming the file, line and key on failure
 * \return 0 or -EINVAL
 */
[[nodiscard]] int parseConfig(std::string_view text, std::string_view sourceName, Config *config,
			      std::string *error);

/**
 * \brief Apply one command-line override "section.key=value" (strings need no quotes, lists are
 * comma-separated). \return 0 or -EINVAL with one line in `error`
 */
[[nodiscard]] int applyOverride(std::string_view assignment, Config *config, std::string *error);

/**
 * \brief The avatar package of `name` in `directory`: `directory/name` if it exists, else
 * `directory/name.fkavatar` (how the default avatars are installed), else an empty path.
 */
std::filesystem::path avatarPackagePath(const std::string &directory, const std::string &name);

/**
 * \brief Cross-key checks that need the file system: the avatars exist (unless "builtin" or one of
 * `embeddedAvatars`, the default avatars built into the program), the file display has a path.
 * \return 0 or -EINVAL / -ENOENT with one line in `error`
 */
[[nodiscard]] int validateConfig(const Config &config, std::string *error,
				 std::span<const std::string> embeddedAvatars = {});

inline constexpr std::string_view kDefaultConfigPath = "/etc/facekiosk/facekiosk.toml";

/**
 * \brief Load the configuration for the daemon: defaults, then the file, then overrides, then validation.
 * A missing file is an error, except the default path `kDefaultConfigPath` when `explicitPath` is false
 * (built-in defaults, as documented). \return 0 or -errno with one line in `error`
 */
[[nodiscard]] int loadConfig(const std::string &path, bool explicitPath, std::span<const std::string> overrides,
			     Config *config, std::string *error, std::span<const std::string> embeddedAvatars = {});

} /* namespace facekiosk::appliance */
