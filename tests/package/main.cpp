// Two unit segments 1 m apart, parallel: exact must say 1 - 0.25 - 0.25 = 0.5 m.
#include <capwatch/backends/exact.hpp>

#include <cstdio>

int main() {
  capwatch::Registry registry;
  capwatch::register_exact(registry);
  capwatch::Capsule a, b;
  a.p1_W = {1, 0, 0};
  a.radius_m = 0.25;
  b.p0_W = {0, 1, 0};
  b.p1_W = {1, 1, 0};
  b.radius_m = 0.25;
  const double d = registry.create("exact")->distance(a, b).distance_m;
  std::printf("%.17g\n", d);
  return d == 0.5 ? 0 : 1;
}
