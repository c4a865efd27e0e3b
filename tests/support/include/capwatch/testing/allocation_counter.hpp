#pragma once
// Counts every global operator new of the test binary that links capwatch::test_allocation_counter,
// to prove that a code path allocates nothing: read allocations() before and after it.

namespace capwatch::testing {

long allocations();

}  // namespace capwatch::testing
