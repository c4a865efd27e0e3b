#include "capwatch/testing/allocation_counter.hpp"

#include <atomic>
#include <cstdlib>
#include <new>

// The replacement pairs malloc with free, which GCC cannot see through and warns about.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace capwatch::testing {

long allocations() { return g_allocations.load(); }

}  // namespace capwatch::testing
