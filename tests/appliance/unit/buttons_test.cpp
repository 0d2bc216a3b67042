#include <gtest/gtest.h>
#include <vector>

#include "appliance/buttons.h"

using namespace facekiosk::appliance;

namespace {

constexpr int64_t kMs = 1000000;

/* Feed raw levels (active low: 0 = pressed) and poll every ms; collect the decoded events. */
struct Bench {
	ButtonDecoder decoder{30, 3000, true};
	std::vector<ButtonEvent> out;
	int64_t now = 1000 * kMs;

	void level(int line, bool high) { decoder.onLineEvent(LineEvent{line, high, now}); }
	void advance(int64_t ms)
	{
		for (int64_t i = 0; i < ms; ++i) {
			now += kMs;
			while (auto e = decoder.poll(now))
				out.push_back(*e);
		}
	}
};

} /* namespace */

TEST(ButtonDecoder, ShortPressOnRelease)
{
	Bench b;
	b.level(0, false); /* pressed */
	b.advance(100);
	EXPECT_TRUE(b.out.empty()) << "delivered on release, so that a long press is not also a short one";
	b.level(0, true);
	b.advance(50);
	ASSERT_EQ(b.out.size(), 1u);
	EXPECT_EQ(b.out[0].button, Button::NextPerson);
	EXPECT_FALSE(b.out[0].longPress);
}

TEST(ButtonDecoder, BounceIsOnePress)
{
	Bench b;
	for (int i = 0; i < 6; ++i) { /* 12 ms of contact bounce */
		b.level(2, i % 2);
		b.advance(2);
	}
	b.level(2, false);
	b.advance(200);
	for (int i = 0; i < 6; ++i) {
		b.level(2, i % 2 == 0);
		b.advance(2);
	}
	b.level(2, true);
	b.advance(100);
	ASSERT_EQ(b.out.size(), 1u);
	EXPECT_EQ(b.out[0].button, Button::NextAvatar);
}

TEST(ButtonDecoder, GlitchShorterThanDebounceIsIgnored)
{
	Bench b;
	b.level(1, false);
	b.advance(10);
	b.level(1, true);
	b.advance(200);
	EXPECT_TRUE(b.out.empty());
}

TEST(ButtonDecoder, LongPressWhileHeldAndNoShortPressAfter)
{
	Bench b;
	b.level(3, false);
	b.advance(2990);
	EXPECT_TRUE(b.out.empty());
	b.advance(20);
	ASSERT_EQ(b.out.size(), 1u);
	EXPECT_TRUE(b.out[0].longPress);
	EXPECT_EQ(b.out[0].button, Button::RestartLearning);
	b.advance(2000);
	b.level(3, true);
	b.advance(100);
	EXPECT_EQ(b.out.size(), 1u);
}

TEST(ButtonDecoder, ActiveHighWiring)
{
	ButtonDecoder d(30, 3000, false);
	d.onLineEvent({0, true, 0});
	EXPECT_FALSE(d.poll(50 * kMs));
	d.onLineEvent({0, false, 60 * kMs});
	auto e = d.poll(100 * kMs);
	ASSERT_TRUE(e);
	EXPECT_EQ(e->button, Button::NextPerson);
}

TEST(FakeLineSource, InjectedRecordsBecomeEvents)
{
	ButtonLineNames names{"A", "B", "C", "D"};
	auto src = FakeLineSource::create(names);
	ASSERT_TRUE(src);
	ASSERT_EQ(src->inject(Button::PreviousPerson, false), 0);
	ASSERT_EQ(src->inject(Button::RestartLearning, true), 0);
	LineEvent ev[8];
	int n = src->readEvents(src->fds()[0], ev);
	ASSERT_EQ(n, 2);
	EXPECT_EQ(ev[0].line, 1);
	EXPECT_FALSE(ev[0].high);
	EXPECT_EQ(ev[1].line, 3);
	EXPECT_TRUE(ev[1].high);
	EXPECT_EQ(src->readEvents(src->fds()[0], ev), 0);
}
