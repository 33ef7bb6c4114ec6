#pragma once
// Counts heap allocations made by the current thread inside a scope, to prove that a control
// cycle allocates nothing:
//
//   openmaster::test::AllocGuard guard;
//   controller.update(...);
//   EXPECT_EQ(guard.allocations(), 0);
//
// Counts every malloc-family call (operator new, Eigen's aligned_malloc, plain malloc): through
// AddressSanitizer's malloc hook in sanitized builds, through counting malloc wrappers otherwise
// (tests/support/alloc_guard.cpp; test executables only).

#include <cstdint>

namespace openmaster::test {

class AllocGuard {
 public:
  AllocGuard();
  ~AllocGuard();
  AllocGuard(const AllocGuard&) = delete;
  AllocGuard& operator=(const AllocGuard&) = delete;
  [[nodiscard]] int64_t allocations() const;

 private:
  int64_t start_;
  bool was_active_;
};

// Total operator-new calls on this thread since start (for diagnostics).
int64_t thread_allocation_count();

}  // namespace openmaster::test
