#include "support/alloc_guard.hpp"

#include <cstddef>
#include <cstdlib>

// Every heap allocation, whether from operator new, Eigen's aligned_malloc or plain malloc, goes
// through malloc & co. Under AddressSanitizer we count through its malloc hook; otherwise the
// test executable replaces glibc's malloc family with thin counting wrappers.

namespace {
thread_local int64_t g_count = 0;
thread_local bool g_active = false;
inline void count_one() {
  if (g_active) ++g_count;
}
}  // namespace

#if defined(__SANITIZE_ADDRESS__)
// Declared here: GCC ships the sanitizer runtime but not its interface headers.
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*,
                                                                             std::size_t),
                                                         void (*free_hook)(const volatile void*));
namespace {
void on_malloc(const volatile void*, std::size_t) { count_one(); }
void on_free(const volatile void*) {}
[[maybe_unused]] const int g_hooks_installed =
    __sanitizer_install_malloc_and_free_hooks(&on_malloc, &on_free);
}  // namespace
#else
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t size) {
  count_one();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  count_one();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  count_one();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t align, std::size_t size) {
  count_one();
  return __libc_memalign(align, size);
}
void* aligned_alloc(std::size_t align, std::size_t size) {
  count_one();
  return __libc_memalign(align, size);
}
int posix_memalign(void** out, std::size_t align, std::size_t size) {
  count_one();
  void* p = __libc_memalign(align, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
void free(void* p) { __libc_free(p); }
}
#endif

namespace openmaster::test {

AllocGuard::AllocGuard() : start_(g_count), was_active_(g_active) { g_active = true; }
AllocGuard::~AllocGuard() { g_active = was_active_; }
int64_t AllocGuard::allocations() const { return g_count - start_; }
int64_t thread_allocation_count() { return g_count; }

}  // namespace openmaster::test
