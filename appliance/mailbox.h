#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace facekiosk::appliance {

/**
 * \brief A latest-wins mailbox between one writer thread and one reader thread (a triple buffer, as
 * libfreenect's c_sync bufs[3]). The writer fills back(), publish() swaps it with the middle slot; the
 * reader's take() swaps the middle with its front slot when something new was published. Old values are
 * overwritten, never queued, so the reader always sees the newest complete value. The slots are
 * allocated once by the owner (T's constructor or a configure step); the exchange is one atomic swap.
 *
 * The optional wait (waitFor()) uses a mutex + condition variable only for the wake-up, never for the
 * data: the writer never blocks on the reader.
 *
 * \context back()/publish(): the writer thread; take()/front()/waitFor(): the reader thread.
 */
template<typename T>
class Mailbox
{
public:
	Mailbox() = default;
	Mailbox(const Mailbox &) = delete;
	Mailbox &operator=(const Mailbox &) = delete;

	/** \brief All three slots, e.g. to allocate their buffers before streaming. \context before the threads start */
	std::array<T, 3> &slots() { return slots_; }

	/** \brief The slot the writer fills next. */
	T &back() { return slots_[back_]; }

	/** \brief Hand back() to the reader. \return true when an unread value was overwritten (a dropped frame) */
	bool publish()
	{
		uint32_t prev = middle_.exchange(back_ | kFresh, std::memory_order_acq_rel);
		back_ = prev & kIndexMask;
		published_.fetch_add(1, std::memory_order_relaxed);
		{
			std::lock_guard<std::mutex> lock(wakeMutex_);
			wakeSeq_++;
		}
		wake_.notify_one();
		bool dropped = prev & kFresh;
		if (dropped)
			dropped_.fetch_add(1, std::memory_order_relaxed);
		return dropped;
	}

	/** \brief Take the newest published value, if any arrived since the last take(). */
	bool take()
	{
		if (!(middle_.load(std::memory_order_acquire) & kFresh))
			return false;
		uint32_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
		front_ = prev & kIndexMask;
		return true;
	}

	/** \brief The reader's current value (the last one taken). */
	T &front() { return slots_[front_]; }

	/** \brief Wait until a value is published or `timeout` passes, then take(). \return true when a new value was taken */
	template<typename Rep, typename Period>
	bool waitFor(std::chrono::duration<Rep, Period> timeout)
	{
		if (take())
			return true;
		std::unique_lock<std::mutex> lock(wakeMutex_);
		uint64_t seen = wakeSeq_;
		wake_.wait_for(lock, timeout, [&] { return wakeSeq_ != seen || interrupted_; });
		interrupted_ = false;
		lock.unlock();
		return take();
	}

	/** \brief Wake a reader blocked in waitFor() (e.g. to stop it). \context any thread */
	void interrupt()
	{
		{
			std::lock_guard<std::mutex> lock(wakeMutex_);
			interrupted_ = true;
		}
		wake_.notify_all();
	}

	uint64_t published() const { return published_.load(std::memory_order_relaxed); }
	/** \brief Values overwritten before the reader took them. */
	uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

private:
	static constexpr uint32_t kFresh = 4;
	static constexpr uint32_t kIndexMask = 3;

	std::array<T, 3> slots_{};
	uint32_t back_ = 0;                /* writer only */
	std::atomic<uint32_t> middle_{1};  /* shared: index | kFresh */
	uint32_t front_ = 2;               /* reader only */
	std::atomic<uint64_t> published_{0};
	std::atomic<uint64_t> dropped_{0};

	std::mutex wakeMutex_;
	std::condition_variable wake_;
	uint64_t wakeSeq_ = 0;     /* guarded by wakeMutex_ */
	bool interrupted_ = false; /* guarded by wakeMutex_ */
};

} /* namespace facekiosk::appliance */
