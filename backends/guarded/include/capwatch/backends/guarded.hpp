#pragma once
// The guarded mode: a decorator that runs any backend in a worker process with a time box, so that
// a library that asserts, faults or spins on some input fails that query instead of taking the
// calling process down (docs/backends.md, "Guarded mode"; docs/design.md for the process model).

#include "capwatch/core/backend.hpp"
#include "capwatch/core/registry.hpp"

#include <sys/types.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace capwatch {

/// Pairs of one round trip at most; a longer batch is sent in several round trips of this size.
inline constexpr std::uint32_t kGuardMaxPairsPerTrip = 4096;
/// Capsules of one round trip at most (a batch over more capsules sends two per pair).
inline constexpr std::uint32_t kGuardMaxCapsulesPerTrip = 2 * kGuardMaxPairsPerTrip;

/// Runs `inner` in a worker process (fork at construction; a fresh one after every failure).
/// Every query is one round trip over a socket pair with fixed-size binary records, answered
/// within the time box or failed: on a timeout, an EOF (the worker died) or a garbled answer the
/// worker is killed (SIGKILL) and reaped, every result of the round trip is Status::failed with
/// last_failure() saying why, and the next query goes to a fresh worker. The worker dies with its
/// parent (PR_SET_PDEATHSIG, and EOF on its socket). Not thread safe, like every backend: clone()
/// gives an independent instance with its own worker.
class GuardedBackend final : public DistanceBackend {
 public:
  /// inner is never called in this process: each worker calls its own copy of it.
  GuardedBackend(std::unique_ptr<DistanceBackend> inner, double timeout_s);
  ~GuardedBackend() override;
  GuardedBackend(const GuardedBackend&) = delete;
  GuardedBackend& operator=(const GuardedBackend&) = delete;

  std::string_view name() const override { return inner_->name(); }
  BackendCapabilities capabilities() const override { return capabilities_; }

  std::unique_ptr<DistanceBackend> clone() const override;

  /// Why the last query failed in the guard ("fcl-gjk: the worker was killed by signal 6
  /// (SIGABRT)", ...); empty when the last query's round trip succeeded (its results may still
  /// carry the backend's own statuses).
  const std::string& last_failure() const { return last_failure_; }
  /// Round trips that failed since construction (tests, diagnostics).
  std::uint64_t failures() const { return failures_; }
  /// The current worker's pid, or -1 when none is running (tests).
  pid_t worker_pid() const { return pid_; }
  double timeout_s() const { return timeout_s_; }

 protected:
  DistanceResult do_distance(const Capsule& a, const Capsule& b) override;
  /// A failed round trip answers true: an unknown pair is a contact, never clear.
  bool do_intersects(const Capsule& a, const Capsule& b, double inflate_m) override;
  /// One round trip for the whole batch (up to kGuardMaxPairsPerTrip pairs).
  void do_distance_batch(std::span<const Capsule> capsules, std::span<const PairIndex> pairs,
                         std::span<DistanceResult> out) override;
  /// The lean batch through the same one round trip per batch (not one per pair).
  void do_signed_distance_batch(const CapsuleBuffer& capsules, std::span<const PairIndex> pairs,
                                std::span<double> distance_m) override;

 private:
  struct Trip;
  bool start_worker();
  void stop_worker();
  /// Sends the request in trip, receives its answer; false (worker killed, last_failure_ set) on
  /// any failure.
  bool round_trip(Trip& trip);
  void fail(const std::string& why);

  std::unique_ptr<DistanceBackend> inner_;
  BackendCapabilities capabilities_;
  double timeout_s_;
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string last_failure_;
  std::uint64_t failures_ = 0;
  std::uint64_t seq_ = 0;  // numbers the requests; an answer must carry its request's
  std::vector<unsigned char> buffer_;  // reused request/answer bytes
  std::vector<Capsule> lean_capsules_;        // scratch of do_signed_distance_batch
  std::vector<DistanceResult> lean_results_;  // scratch of do_signed_distance_batch
};

/// If backend is a GuardedBackend, its last_failure(), else empty.
std::string guard_failure(const DistanceBackend& backend);

/// backend.distance_batch of `pairs` over `capsules` into `out`; when the guard failed the batch
/// (a library that crashed or spun on one of its pairs fails every pair of its round trip), the
/// batch is redone pair by pair, so that only the pairs the library cannot answer fail, each
/// reported to on_failed(index in pairs, guard_failure) when given. The one rule of `capwatch
/// pairs` and of Python's Backend.distance_batch. Without a guard, one distance_batch.
void distance_batch_isolating_failures(
    DistanceBackend& backend, std::span<const Capsule> capsules, std::span<const PairIndex> pairs,
    std::span<DistanceResult> out,
    const std::function<void(std::size_t, const std::string&)>& on_failed = {});

/// Installs GuardedBackend as the registry's guard (Registry::set_guard).
void register_guard(Registry& registry);

}  // namespace capwatch
