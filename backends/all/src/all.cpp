#include "capwatch/backends/all.hpp"

#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/guarded.hpp"
#include "capwatch/backends/paper.hpp"
#include "capwatch/backends/reference.hpp"
#ifdef CAPWATCH_HAS_FCL
#include "capwatch/backends/fcl.hpp"
#endif
#ifdef CAPWATCH_HAS_BULLET
#include "capwatch/backends/bullet.hpp"
#endif
#ifdef CAPWATCH_HAS_LIBCCD
#include "capwatch/backends/libccd.hpp"
#endif

namespace capwatch {

void register_compiled_backends(Registry& registry) {
  register_paper(registry);
  register_exact(registry);
  register_reference(registry);
#ifdef CAPWATCH_HAS_FCL
  register_fcl(registry);  // fcl and fcl-gjk
#endif
#ifdef CAPWATCH_HAS_BULLET
  register_bullet(registry);  // bullet and bullet-gjk
#endif
#ifdef CAPWATCH_HAS_LIBCCD
  register_libccd(registry);
#endif
  register_guard(registry);  // GuardMode: a worker process for the backends not crash-safe
}

Registry make_registry() {
  Registry r;
  register_compiled_backends(r);
  return r;
}

}  // namespace capwatch
