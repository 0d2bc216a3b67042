#include "appliance/config.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <variant>

/* toml++ header-only and without exceptions in this file alone: project code does not throw. */
#define TOML_HEADER_ONLY 1
#define TOML_EXCEPTIONS 0
#include <toml++/toml.h>

namespace facekiosk::appliance {

namespace {

using Slot = std::variant<bool *, int *, int64_t *, std::string *, std::vector<std::string> *>;

struct KeyEntry {
	KeyInfo info;
	Slot (*slot)(Config &);
};

constexpr std::string_view kSources[] = {"kinect", "synthetic"};
constexpr std::string_view kBackends[] = {"auto", "drm", "fbdev", "window", "file", "none"};
constexpr std::string_view kButtonBackends[] = {"gpiod", "fake", "none"};
constexpr std::string_view kLogLevels[] = {"trace", "debug", "info", "warn", "error", "off"};
constexpr int64_t kNoMin = 0;
constexpr int64_t kNoMax = 0;

#define FK_KEY(name, kind, lo, hi, choices, member) \
	KeyEntry{KeyInfo{name, KeyKind::kind, lo, hi, choices}, [](Config &c) -> Slot { return &c.member; }}

const KeyEntry kKeys[] = {
	FK_KEY("camera.source", String, kNoMin, kNoMax, kSources, camera.source),
	FK_KEY("camera.retry_interval_ms", Int, 100, 60000, {}, camera.retryIntervalMs),
	FK_KEY("camera.led", Bool, kNoMin, kNoMax, {}, camera.led),
	FK_KEY("camera.tilt_follow", Bool, kNoMin, kNoMax, {}, camera.tiltFollow),
	FK_KEY("camera.tilt_max_degrees", Int, 0, 27, {}, camera.tiltMaxDegrees),
	FK_KEY("camera.depth_registered", Bool, kNoMin, kNoMax, {}, camera.depthRegistered),
	FK_KEY("pipeline.max_people", Int, 1, 8, {}, pipeline.maxPeople),
	FK_KEY("pipeline.attract_after_ms", Int, 0, 600000, {}, pipeline.attractAfterMs),
	FK_KEY("pipeline.switching_ms", Int, 0, 10000, {}, pipeline.switchingMs),
	FK_KEY("avatar.directory", String, kNoMin, kNoMax, {}, avatar.directory),
	FK_KEY("avatar.names", StringList, 1, 64, {}, avatar.names),
	FK_KEY("avatar.initial", String, kNoMin, kNoMax, {}, avatar.initial),
	FK_KEY("display.backend", String, kNoMin, kNoMax, kBackends, display.backend),
	FK_KEY("display.device", String, kNoMin, kNoMax, {}, display.device),
	FK_KEY("display.file_path", String, kNoMin, kNoMax, {}, display.filePath),
	FK_KEY("display.width", Int, 160, 3840, {}, display.width),
	FK_KEY("display.height", Int, 120, 2160, {}, display.height),
	FK_KEY("display.fps", Int, 1, 120, {}, display.fps),
	FK_KEY("display.mirror", Bool, kNoMin, kNoMax, {}, display.mirror),
	FK_KEY("display.status_overlay_s", Int, 1, 3600, {}, display.statusOverlayS),
	FK_KEY("buttons.backend", String, kNoMin, kNoMax, kButtonBackends, buttons.backend),
	FK_KEY("buttons.chip", String, kNoMin, kNoMax, {}, buttons.chip),
	FK_KEY("buttons.next_person", String, kNoMin, kNoMax, {}, buttons.nextPerson),
	FK_KEY("buttons.previous_person", String, kNoMin, kNoMax, {}, buttons.previousPerson),
	FK_KEY("buttons.next_avatar", String, kNoMin, kNoMax, {}, buttons.nextAvatar),
	FK_KEY("buttons.restart_learning", String, kNoMin, kNoMax, {}, buttons.restartLearning),
	FK_KEY("buttons.active_low", Bool, kNoMin, kNoMax, {}, buttons.activeLow),
	FK_KEY("buttons.debounce_ms", Int, 1, 1000, {}, buttons.debounceMs),
	FK_KEY("buttons.long_press_ms", Int, 100, 60000, {}, buttons.longPressMs),
	FK_KEY("buttons.fake_path", String, kNoMin, kNoMax, {}, buttons.fakePath),
	FK_KEY("metrics.textfile", String, kNoMin, kNoMax, {}, metrics.textfile),
	FK_KEY("metrics.interval_s", Int, 1, 3600, {}, metrics.intervalS),
	FK_KEY("runtime.frames", Int, 0, INT64_MAX, {}, runtime.frames),
	FK_KEY("runtime.duration_s", Int, 0, 31536000, {}, runtime.durationS),
	FK_KEY("runtime.log_level", String, kNoMin, kNoMax, kLogLevels, runtime.logLevel),
	FK_KEY("runtime.frame_log", String, kNoMin, kNoMax, {}, runtime.frameLog),
	FK_KEY("runtime.realtime_priority", Int, 0, 99, {}, runtime.realtimePriority),
	FK_KEY("runtime.present_latency_ms", Int, 0, 1000, {}, runtime.presentLatencyMs),
};

#undef FK_KEY

const KeyInfo *const kInfos = [] {
	static KeyInfo infos[std::size(kKeys)];
	for (std::size_t i = 0; i < std::size(kKeys); ++i)
		infos[i] = kKeys[i].info;
	return infos;
}();

const KeyEntry *findKey(std::string_view name)
{
	for (const KeyEntry &k : kKeys) {
		if (k.info.name == name)
			return &k;
	}
	return nullptr;
}

bool isSection(std::string_view name)
{
	for (const KeyEntry &k : kKeys) {
		if (k.info.name.substr(0, k.info.name.find('.')) == name)
			return true;
	}
	return false;
}

/* Control characters escaped, so that an error message stays on one line. */
std::string oneLine(std::string_view text)
{
	std::string out;
	out.reserve(text.size());
	for (char ch : text) {
		if (ch == '\n')
			out += "\\n";
		else if (ch == '\r')
			out += "\\r";
		else if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f)
			out += '?';
		else
			out += ch;
	}
	return out;
}

std::string where(std::string_view source, uint32_t line)
{
	std::string s(source);
	if (line > 0)
		s += ":" + std::to_string(line);
	return s + ": ";
}

std::string joinChoices(std::span<const std::string_view> choices)
{
	std::string s;
	for (std::string_view c : choices) {
		if (!s.empty())
			s += ", ";
		s += c;
	}
	return s;
}

const char *kindName(KeyKind kind)
{
	switch (kind) {
	case KeyKind::Bool:
		return "a boolean (true or false)";
	case KeyKind::Int:
		return "an integer";
	case KeyKind::String:
		return "a string";
	case KeyKind::StringList:
		return "an array of strings";
	}
	return "?";
}

/* The typed value of one key, checked against its kind, range and choices before it is stored. */
using Value = std::variant<bool, int64_t, std::string, std::vector<std::string>>;

int checkValue(const KeyInfo &info, const Value &value, std::string *problem)
{
	if (info.kind == KeyKind::Int) {
		int64_t v = std::get<int64_t>(value);
		if (v < info.min || v > info.max) {
			*problem = std::to_string(v) + " is out of range [" + std::to_string(info.min) + ", " +
				   std::to_string(info.max) + "]";
			return -EINVAL;
		}
	} else if (info.kind == KeyKind::String && !info.choices.empty()) {
		const std::string &v = std::get<std::string>(value);
		for (std::string_view c : info.choices) {
			if (c == v)
				return 0;
		}
		*problem = "\"" + v + "\" is not one of: " + joinChoices(info.choices);
		return -EINVAL;
	} else if (info.kind == KeyKind::StringList) {
		const auto &v = std::get<std::vector<std::string>>(value);
		if (static_cast<int64_t>(v.size()) < info.min || static_cast<int64_t>(v.size()) > info.max) {
			*problem = "needs " + std::to_string(info.min) + " to " + std::to_string(info.max) +
				   " entries, got " + std::to_string(v.size());
			return -EINVAL;
		}
		for (const std::string &s : v) {
			if (s.empty()) {
				*problem = "an entry is empty";
				return -EINVAL;
			}
		}
	}
	return 0;
}

void store(const KeyEntry &key, Config *config, Value value)
{
	std::visit(
		[&](auto *slot) {
			using T = std::remove_pointer_t<decltype(slot)>;
			if constexpr (std::is_same_v<T, bool>)
				*slot = std::get<bool>(value);
			else if constexpr (std::is_same_v<T, int>)
				*slot = static_cast<int>(std::get<int64_t>(value)); /* range checked to fit */
			else if constexpr (std::is_same_v<T, int64_t>)
				*slot = std::get<int64_t>(value);
			else if constexpr (std::is_same_v<T, std::string>)
				*slot = std::move(std::get<std::string>(value));
			else
				*slot = std::move(std::get<std::vector<std::string>>(value));
		},
		key.slot(*config));
}

/* Convert a TOML node to the key's kind. \return nullopt when the TOML type does not match */
std::optional<Value> fromNode(KeyKind kind, const toml::node &node)
{
	switch (kind) {
	case KeyKind::Bool:
		if (auto v = node.value_exact<bool>())
			return Value{*v};
		return std::nullopt;
	case KeyKind::Int:
		if (auto v = node.value_exact<int64_t>())
			return Value{*v};
		return std::nullopt;
	case KeyKind::String:
		if (auto v = node.value_exact<std::string>())
			return Value{*v};
		return std::nullopt;
	case KeyKind::StringList: {
		const toml::array *arr = node.as_array();
		if (!arr)
			return std::nullopt;
		std::vector<std::string> out;
		for (const toml::node &e : *arr) {
			auto s = e.value_exact<std::string>();
			if (!s)
				return std::nullopt;
			out.push_back(*s);
		}
		return Value{std::move(out)};
	}
	}
	return std::nullopt;
}

const char *tomlTypeName(const toml::node &node)
{
	switch (node.type()) {
	case toml::node_type::table:
		return "a table";
	case toml::node_type::array:
		return "an array";
	case toml::node_type::string:
		return "a string";
	case toml::node_type::integer:
		return "an integer";
	case toml::node_type::floating_point:
		return "a float";
	case toml::node_type::boolean:
		return "a boolean";
	default:
		return "a date/time";
	}
}

/*
 * TOML allows non-ASCII bytes only inside strings and comments. toml++ 3.3.0 (Debian 12) reaches
 * TOML_UNREACHABLE on some non-ASCII characters elsewhere (found by tests/appliance/fuzz), so they are
 * rejected here first. \return the 1-based line of the first offending byte, 0 when there is none
 */
/* TOML forbids control characters other than tab, CR and LF anywhere; toml++ 3.3.0 misreads some of
 * them (a NUL, for one) badly enough to reach its "unreachable" code, so they are refused first.
 * \return the 1-based line of the first one, or 0 */
uint32_t controlCharacterLine(std::string_view t)
{
	uint32_t line = 1;
	for (char c : t) {
		const auto u = static_cast<unsigned char>(c);
		if (c == '\n')
			line++;
		else if ((u < 0x20 && c != '\t' && c != '\r') || u == 0x7f)
			return line;
	}
	return 0;
}

uint32_t nonAsciiOutsideComments(std::string_view t)
{
	/* toml++ 3.3.0 classifies non-ASCII code points with tables that reach TOML_UNREACHABLE for some of
	 * them, in bare keys and (while reporting an error) in strings alike: the fuzzer found both. Only
	 * comments are safe, so non-ASCII is refused everywhere else. */
	uint32_t line = 1;
	for (size_t i = 0; i < t.size(); ++i) {
		char c = t[i];
		if (c == '\n') {
			line++;
		} else if (c == '"' || c == '\'') {
			/* Skip a string so that a '#' inside it does not start a comment; its bytes are still checked. */
			bool multi = t.substr(i, 3) == std::string(3, c);
			size_t j = i + (multi ? 3 : 1);
			for (; j < t.size(); ++j) {
				if (static_cast<unsigned char>(t[j]) >= 0x80)
					return line;
				if (c == '"' && t[j] == '\\') {
					j++;
					if (j < t.size() && static_cast<unsigned char>(t[j]) >= 0x80)
						return line;
					if (j < t.size() && t[j] == '\n')
						line++;
					continue;
				}
				if (t[j] == '\n') {
					line++;
					if (!multi)
						break; /* unterminated: toml++ reports it */
				}
				if (multi ? t.substr(j, 3) == std::string(3, c) : t[j] == c)
					break;
			}
			i = multi ? std::min(j + 2, t.size()) : j;
		} else if (c == '#') {
			while (i + 1 < t.size() && t[i + 1] != '\n')
				i++;
		} else if (static_cast<unsigned char>(c) >= 0x80) {
			return line;
		}
	}
	return 0;
}

/* Every error is one line, even when it quotes input that holds a newline (toml++ messages, string values). */
int fail(std::string *error, std::string_view msg, int ret = -EINVAL)
{
	if (error)
		*error = oneLine(msg);
	return ret;
}

} /* namespace */

std::span<const KeyInfo> configKeys()
{
	return {kInfos, std::size(kKeys)};
}

std::optional<std::string> configValueText(const Config &config, std::string_view key)
{
	const KeyEntry *k = findKey(key);
	if (!k)
		return std::nullopt;
	Config &c = const_cast<Config &>(config); /* slot() only hands out the address; nothing is written */
	std::string out;
	std::visit(
		[&](auto *slot) {
			using T = std::remove_pointer_t<decltype(slot)>;
			auto quote = [](const std::string &s) {
				std::string q = "\"";
				for (char ch : s) {
					if (ch == '"' || ch == '\\')
						q += '\\';
					q += ch;
				}
				return q + "\"";
			};
			if constexpr (std::is_same_v<T, bool>)
				out = *slot ? "true" : "false";
			else if constexpr (std::is_same_v<T, int> || std::is_same_v<T, int64_t>)
				out = std::to_string(*slot);
			else if constexpr (std::is_same_v<T, std::string>)
				out = quote(*slot);
			else {
				out = "[";
				for (std::size_t i = 0; i < slot->size(); ++i)
					out += (i ? ", " : "") + quote((*slot)[i]);
				out += "]";
			}
		},
		k->slot(c));
	return out;
}

int parseConfig(std::string_view text, std::string_view sourceName, Config *config, std::string *error)
{
	if (uint32_t line = controlCharacterLine(text))
		return fail(error, where(sourceName, line) + "syntax error: a control character (TOML allows only tab, CR and LF)");
	if (uint32_t line = nonAsciiOutsideComments(text))
		return fail(error, where(sourceName, line) + "syntax error: a non-ASCII character outside a comment");
	toml::parse_result result = toml::parse(text, sourceName);
	if (!result) {
		const toml::parse_error &e = result.error();
		return fail(error, where(sourceName, e.source().begin.line) + "syntax error: " +
					   std::string(e.description()));
	}
	Config parsed = *config;
	for (auto &&[sectionKey, sectionNode] : result.table()) {
		std::string section(sectionKey.str());
		uint32_t sectionLine = sectionKey.source().begin.line;
		if (!isSection(section))
			return fail(error, where(sourceName, sectionLine) + "unknown section [" + section + "]");
		const toml::table *table = sectionNode.as_table();
		if (!table)
			return fail(error, where(sourceName, sectionLine) + section + ": expected a table [" + section +
						   "], got " + tomlTypeName(sectionNode));
		for (auto &&[key, node] : *table) {
			std::string name = section + "." + std::string(key.str());
			uint32_t line = key.source().begin.line;
			const KeyEntry *entry = findKey(name);
			if (!entry)
				return fail(error, where(sourceName, line) + "unknown key '" + name + "'");
			std::optional<Value> value = fromNode(entry->info.kind, node);
			if (!value)
				return fail(error, where(sourceName, line) + name + ": expected " +
							   kindName(entry->info.kind) + ", got " + tomlTypeName(node));
			std::string problem;
			if (checkValue(entry->info, *value, &problem) < 0)
				return fail(error, where(sourceName, line) + name + ": " + problem);
			store(*entry, &parsed, std::move(*value));
		}
	}
	*config = std::move(parsed);
	return 0;
}

int applyOverride(std::string_view assignment, Config *config, std::string *error)
{
	std::size_t eq = assignment.find('=');
	if (eq == std::string_view::npos)
		return fail(error, "--set " + std::string(assignment) + ": expected section.key=value");
	std::string name(assignment.substr(0, eq));
	std::string text(assignment.substr(eq + 1));
	const KeyEntry *entry = findKey(name);
	if (!entry)
		return fail(error, "--set: unknown key '" + name + "'");
	auto bad = [&](const std::string &what) { return fail(error, "--set " + name + ": " + what); };

	Value value;
	switch (entry->info.kind) {
	case KeyKind::Bool:
		if (text == "true")
			value = true;
		else if (text == "false")
			value = false;
		else
			return bad("expected a boolean (true or false), got '" + text + "'");
		break;
	case KeyKind::Int: {
		int64_t v = 0;
		auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
		if (ec != std::errc() || end != text.data() + text.size() || text.empty())
			return bad("expected an integer, got '" + text + "'");
		value = v;
		break;
	}
	case KeyKind::String:
		if (text.size() >= 2 && text.front() == '"' && text.back() == '"')
			text = text.substr(1, text.size() - 2);
		value = text;
		break;
	case KeyKind::StringList: {
		std::vector<std::string> list;
		std::stringstream ss(text);
		std::string item;
		while (std::getline(ss, item, ','))
			list.push_back(item);
		value = std::move(list);
		break;
	}
	}
	std::string problem;
	if (checkValue(entry->info, value, &problem) < 0)
		return bad(problem);
	store(*entry, config, std::move(value));
	return 0;
}

std::filesystem::path avatarPackagePath(const std::string &directory, const std::string &name)
{
	namespace fs = std::filesystem;
	std::error_code ec;
	for (const fs::path &p : {fs::path(directory) / name, fs::path(directory) / (name + ".fkavatar")}) {
		if (fs::exists(p, ec))
			return p;
	}
	return {};
}

int validateConfig(const Config &config, std::string *error, std::span<const std::string> embeddedAvatars)
{
	namespace fs = std::filesystem;
	bool initialListed = false;
	for (const std::string &name : config.avatar.names) {
		initialListed |= name == config.avatar.initial;
		if (name == "builtin" ||
		    std::find(embeddedAvatars.begin(), embeddedAvatars.end(), name) != embeddedAvatars.end())
			continue;
		if (avatarPackagePath(config.avatar.directory, name).empty())
			return fail(error, "avatar.names: avatar '" + name + "' not found (" +
						   (fs::path(config.avatar.directory) / name).string() + ")",
				    -ENOENT);
	}
	if (!initialListed && !config.avatar.initial.empty())
		return fail(error, "avatar.initial: \"" + config.avatar.initial + "\" is not listed in avatar.names");
	if (config.display.backend == "file" && config.display.filePath.empty())
		return fail(error, "display.file_path: must be set when display.backend is \"file\"");
	if (config.buttons.backend == "fake" && config.buttons.fakePath.empty())
		return fail(error, "buttons.fake_path: must be set when buttons.backend is \"fake\"");
	return 0;
}

int loadConfig(const std::string &path, bool explicitPath, std::span<const std::string> overrides, Config *config,
	       std::string *error, std::span<const std::string> embeddedAvatars)
{
	Config cfg;
	std::ifstream in(path, std::ios::binary);
	if (!in) {
		int err = errno ? errno : ENOENT;
		if (explicitPath || path != kDefaultConfigPath || err != ENOENT)
			return fail(error, path + ": cannot read the configuration file: " + std::strerror(err), -err);
		/* The default file is optional (documented): the built-in defaults apply. */
	} else {
		std::stringstream ss;
		ss << in.rdbuf();
		int ret = parseConfig(ss.str(), path, &cfg, error);
		if (ret < 0)
			return ret;
	}
	for (const std::string &o : overrides) {
		int ret = applyOverride(o, &cfg, error);
		if (ret < 0)
			return ret;
	}
	int ret = validateConfig(cfg, error, embeddedAvatars);
	if (ret < 0)
		return ret;
	*config = std::move(cfg);
	return 0;
}

} /* namespace facekiosk::appliance */
