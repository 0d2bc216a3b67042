#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace facekiosk::appliance {

/** \brief The four kiosk buttons, in configuration order. */
enum class Button { NextPerson = 0, PreviousPerson, NextAvatar, RestartLearning };
inline constexpr int kButtonCount = 4;
const char *buttonName(Button b); /* "next_person", ... (the configuration keys and metric labels) */

/** \brief A raw level change on one button line. `line` is the Button index. */
struct LineEvent {
	int line = 0;
	bool high = false;
	int64_t timestampNs = 0; /* steady clock */
};

/**
 * \brief Where button levels come from: libgpiod (gpiod_buttons.cpp, the only file that includes gpiod.h)
 * or a fake for tests and development (FakeLineSource). Each fd becomes readable when events wait.
 * \context main thread
 */
class LineSource
{
public:
	virtual ~LineSource() = default;
	virtual std::span<const int> fds() const = 0;
	/** \brief Read the pending events of `fd` (non-blocking). \return the number stored, or -errno */
	[[nodiscard]] virtual int readEvents(int fd, std::span<LineEvent> out) = 0;
};

/** \brief The line names of the four buttons, in Button order. */
using ButtonLineNames = std::array<std::string, kButtonCount>;

/**
 * \brief The fake line source: text records "<line-name> <0|1>\n", one per level change, from a pipe
 * (inject(), in-process tests) or a FIFO (buttons.backend = "fake", for subprocess tests and development:
 * `echo "FACEKIOSK_NEXT_PERSON 0" > FIFO`).
 */
class FakeLineSource : public LineSource
{
public:
	/** \brief An in-process pipe; feed it with inject(). \return nullptr on error, logged */
	static std::unique_ptr<FakeLineSource> create(const ButtonLineNames &names);
	/** \brief A FIFO at `path` (created when absent). \return nullptr on error, logged */
	static std::unique_ptr<FakeLineSource> createFifo(const std::string &path, const ButtonLineNames &names);
	~FakeLineSource() override;

	std::span<const int> fds() const override { return {&readFd_, 1}; }
	[[nodiscard]] int readEvents(int fd, std::span<LineEvent> out) override;

	/** \brief Write a level change for `b`. \context any thread \return 0 or -errno */
	[[nodiscard]] int inject(Button b, bool high);

private:
	FakeLineSource(ButtonLineNames names) : names_(std::move(names)) {}
	ButtonLineNames names_;
	int readFd_ = -1;
	int writeFd_ = -1;
	std::string pending_; /* a partial record; reserved at create() */
};

#if FACEKIOSK_HAVE_GPIOD
/** \brief Buttons on a GPIO chip through libgpiod v1 (Debian 12). \return nullptr on error, logged */
std::unique_ptr<LineSource> createGpiodLineSource(const std::string &chip, const ButtonLineNames &names,
						  bool activeLow);
#endif

/** \brief A decoded button action. */
struct ButtonEvent {
	Button button;
	bool longPress = false;
};

/**
 * \brief Debouncing and long presses, pure logic over LineEvents (unit-tested without hardware).
 *
 * A level counts once it has been stable for `debounceMs` (edges in between are bounce). A press
 * released before `longPressMs` is a short press, delivered on release; a press held `longPressMs` is
 * a long press, delivered once while still held (its release then delivers nothing).
 */
class ButtonDecoder
{
public:
	ButtonDecoder(int debounceMs, int longPressMs, bool activeLow);

	void onLineEvent(const LineEvent &event);
	/** \brief Advance time; returns at most one event per call (call again until nullopt). */
	std::optional<ButtonEvent> poll(int64_t nowNs);

private:
	struct Line {
		bool rawActive = false;      /* last raw level, as active/inactive */
		int64_t rawSinceNs = 0;
		bool stableActive = false;
		int64_t pressedAtNs = 0;
		bool longSent = false;
		bool pendingShort = false;
		bool pendingLong = false;
	};
	int64_t debounceNs_;
	int64_t longPressNs_;
	bool activeLow_;
	std::array<Line, kButtonCount> lines_{};
};

} /* namespace facekiosk::appliance */
