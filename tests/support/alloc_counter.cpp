#include "tests/support/alloc_counter.h"

#include <cstdlib>
#include <new>

namespace {
/* Per thread, so that other threads (a USB thread, gtest itself) do not disturb the count. */
thread_local uint64_t tAllocations = 0;

void *countedAlloc(std::size_t size)
{
	++tAllocations;
	if (void *p = std::malloc(size ? size : 1))
		return p;
	throw std::bad_alloc();
}

void *countedAlignedAlloc(std::size_t size, std::align_val_t align)
{
	++tAllocations;
	std::size_t a = static_cast<std::size_t>(align);
	std::size_t rounded = (size + a - 1) / a * a;
	if (void *p = std::aligned_alloc(a, rounded ? rounded : a))
		return p;
	throw std::bad_alloc();
}
} /* namespace */

void *operator new(std::size_t size) { return countedAlloc(size); }
void *operator new[](std::size_t size) { return countedAlloc(size); }
void *operator new(std::size_t size, std::align_val_t a) { return countedAlignedAlloc(size, a); }
void *operator new[](std::size_t size, std::align_val_t a) { return countedAlignedAlloc(size, a); }
void operator delete(void *p) noexcept { std::free(p); }
void operator delete[](void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t) noexcept { std::free(p); }
void operator delete(void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void *p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace facekiosk::test {

AllocCounter::AllocCounter() : start_(tAllocations) {}
AllocCounter::~AllocCounter() = default;
uint64_t AllocCounter::count() const { return tAllocations - start_; }

} /* namespace facekiosk::test */
