#pragma once

#include <cstdint>

namespace facekiosk::test {

/**
 * \brief Counts heap allocations made by the calling thread while it is alive.
 *
 * Link the executable with facekiosk_alloc_counter, which replaces the global operator new.
 *   AllocCounter counter;  runSteadyStateFrames();  EXPECT_EQ(counter.count(), 0u);
 */
class AllocCounter
{
public:
	AllocCounter();
	~AllocCounter();
	AllocCounter(const AllocCounter &) = delete;
	AllocCounter &operator=(const AllocCounter &) = delete;

	/** \brief Allocations by this thread since construction. */
	uint64_t count() const;

private:
	uint64_t start_;
};

} /* namespace facekiosk::test */
