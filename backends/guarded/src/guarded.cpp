#include "capwatch/backends/guarded.hpp"

#include "capwatch/core/format.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace capwatch {

// ---- The wire format: fixed-size records, native byte order (both ends are this binary). ----
namespace {

constexpr std::uint32_t kRequestMagic = 0x43475251;  // "QRGC"
constexpr std::uint32_t kAnswerMagic = 0x43474e41;   // "ANGC"
constexpr std::uint32_t kKindDistance = 1;            // distance_batch over the pairs
constexpr std::uint32_t kKindIntersects = 2;          // intersects(capsule 0, capsule 1, inflate)
constexpr std::uint32_t kAnswerOk = 0;
constexpr std::uint32_t kAnswerThrew = 1;             // the backend threw; detail says what
constexpr std::size_t kDetailChars = 112;

struct RequestHeader {
  std::uint32_t magic;
  std::uint32_t kind;
  std::uint32_t num_capsules;
  std::uint32_t num_pairs;
  double inflate_m;
  std::uint64_t seq;
};
struct WireCapsule {
  double p0[3];
  double p1[3];
  double radius_m;
};
struct WirePair {
  std::uint32_t a;
  std::uint32_t b;
};
struct AnswerHeader {
  std::uint32_t magic;
  std::uint32_t kind;
  std::uint32_t count;      // results that follow
  std::uint32_t outcome;    // kAnswerOk / kAnswerThrew
  std::uint32_t intersects; // kKindIntersects: the answer
  std::uint32_t pad;
  std::uint64_t seq;
  char detail[kDetailChars];  // NUL-terminated
};
struct WireResult {
  double distance_m;
  double axis_distance_m;
  double point_a_W[3];
  double point_b_W[3];
  double condition;
  double mu_a;
  double mu_b;
  std::int32_t status;
  std::int32_t case_id;
};
static_assert(sizeof(RequestHeader) == 32 && sizeof(WireCapsule) == 56 && sizeof(WirePair) == 8);
static_assert(sizeof(AnswerHeader) == 144 && sizeof(WireResult) == 96);

WireCapsule to_wire(const Capsule& c) {
  return {{c.p0_W.x(), c.p0_W.y(), c.p0_W.z()}, {c.p1_W.x(), c.p1_W.y(), c.p1_W.z()}, c.radius_m};
}
Capsule from_wire(const WireCapsule& w) {
  Capsule c;
  c.p0_W = {w.p0[0], w.p0[1], w.p0[2]};
  c.p1_W = {w.p1[0], w.p1[1], w.p1[2]};
  c.radius_m = w.radius_m;
  return c;
}
WireResult to_wire(const DistanceResult& r) {
  return {r.distance_m,
          r.axis_distance_m,
          {r.point_a_W.x(), r.point_a_W.y(), r.point_a_W.z()},
          {r.point_b_W.x(), r.point_b_W.y(), r.point_b_W.z()},
          r.condition,
          r.mu_a,
          r.mu_b,
          static_cast<std::int32_t>(r.status),
          r.case_id};
}
/// False for a status this build does not know (a garbled answer).
bool from_wire(const WireResult& w, DistanceResult& r) {
  if (w.status < 0 || w.status > static_cast<std::int32_t>(Status::failed)) return false;
  r.distance_m = w.distance_m;
  r.axis_distance_m = w.axis_distance_m;
  r.point_a_W = {w.point_a_W[0], w.point_a_W[1], w.point_a_W[2]};
  r.point_b_W = {w.point_b_W[0], w.point_b_W[1], w.point_b_W[2]};
  r.condition = w.condition;
  r.mu_a = w.mu_a;
  r.mu_b = w.mu_b;
  r.status = static_cast<Status>(w.status);
  r.case_id = w.case_id;
  return true;
}

template <class T>
void append(std::vector<unsigned char>& buf, const T& v) {
  // resize and copy, not insert from a pointer range: GCC 12 warns (falsely) that the range
  // insert after a clear() overflows.
  const std::size_t at = buf.size();
  buf.resize(at + sizeof(T));
  std::memcpy(buf.data() + at, &v, sizeof(T));
}
template <class T>
T load(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

// ---- The worker side: blocking reads and writes on its end of the socket pair. ----

bool read_full(int fd, void* data, std::size_t n) {
  auto* p = static_cast<unsigned char*>(data);
  while (n > 0) {
    const ssize_t k = ::read(fd, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

bool write_full(int fd, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  while (n > 0) {
    const ssize_t k = ::send(fd, p, n, MSG_NOSIGNAL);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k;
    n -= static_cast<std::size_t>(k);
  }
  return true;
}

/// The worker's loop: one request, one answer, until EOF (the parent closed its end or died).
[[noreturn]] void worker_main(DistanceBackend& backend, int fd) {
  std::vector<WireCapsule> wire_capsules;
  std::vector<Capsule> capsules;
  std::vector<PairIndex> pairs;
  std::vector<DistanceResult> results;
  std::vector<unsigned char> answer;
  for (;;) {
    RequestHeader h;
    if (!read_full(fd, &h, sizeof h)) _exit(0);
    if (h.magic != kRequestMagic || h.num_capsules > kGuardMaxCapsulesPerTrip ||
        h.num_pairs > kGuardMaxPairsPerTrip ||
        (h.kind != kKindDistance && !(h.kind == kKindIntersects && h.num_capsules == 2))) {
      _exit(3);
    }
    wire_capsules.resize(h.num_capsules);
    pairs.resize(h.kind == kKindDistance ? h.num_pairs : 0);
    if (!read_full(fd, wire_capsules.data(), wire_capsules.size() * sizeof(WireCapsule)) ||
        !read_full(fd, pairs.data(), pairs.size() * sizeof(WirePair))) {
      _exit(0);
    }
    capsules.resize(wire_capsules.size());
    for (std::size_t i = 0; i < capsules.size(); ++i) capsules[i] = from_wire(wire_capsules[i]);
    for (const PairIndex& p : pairs) {
      if (p.a >= capsules.size() || p.b >= capsules.size()) _exit(3);
    }
    AnswerHeader a{};
    a.magic = kAnswerMagic;
    a.kind = h.kind;
    a.seq = h.seq;
    results.assign(pairs.size(), DistanceResult{});
    try {
      if (h.kind == kKindDistance) {
        backend.distance_batch(capsules, pairs, results);
      } else {
        a.intersects = backend.intersects(capsules[0], capsules[1], h.inflate_m) ? 1 : 0;
      }
      a.outcome = kAnswerOk;
    } catch (const std::exception& e) {
      a.outcome = kAnswerThrew;
      std::strncpy(a.detail, e.what(), kDetailChars - 1);
      results.assign(pairs.size(), DistanceResult{});
    } catch (...) {
      a.outcome = kAnswerThrew;
      std::strncpy(a.detail, "an exception of unknown type", kDetailChars - 1);
      results.assign(pairs.size(), DistanceResult{});
    }
    a.count = static_cast<std::uint32_t>(results.size());
    answer.clear();
    append(answer, a);
    for (const DistanceResult& r : results) append(answer, to_wire(r));
    if (!write_full(fd, answer.data(), answer.size())) _exit(0);
  }
}

// ---- The parent side: non-blocking socket, every wait bounded by the round trip's deadline. ----

using Clock = std::chrono::steady_clock;

enum class Io { ok, timeout, closed };

/// Waits for events on fd until deadline.
Io wait_for(int fd, short events, Clock::time_point deadline) {
  for (;;) {
    const auto left = deadline - Clock::now();
    if (left <= Clock::duration::zero()) return Io::timeout;
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
    timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
    pollfd p{fd, events, 0};
    const int k = ::ppoll(&p, 1, &ts, nullptr);
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) return Io::closed;
    if (k == 0) continue;  // re-check the clock
    if (p.revents & events) return Io::ok;
    return Io::closed;  // POLLHUP / POLLERR without the event
  }
}

Io send_all(int fd, const unsigned char* p, std::size_t n, Clock::time_point deadline) {
  while (n > 0) {
    const ssize_t k = ::send(fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (k > 0) {
      p += k;
      n -= static_cast<std::size_t>(k);
      continue;
    }
    if (k < 0 && errno == EINTR) continue;
    if (k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      const Io w = wait_for(fd, POLLOUT, deadline);
      if (w != Io::ok) return w;
      continue;
    }
    return Io::closed;
  }
  return Io::ok;
}

Io recv_all(int fd, unsigned char* p, std::size_t n, Clock::time_point deadline) {
  while (n > 0) {
    const ssize_t k = ::recv(fd, p, n, MSG_DONTWAIT);
    if (k > 0) {
      p += k;
      n -= static_cast<std::size_t>(k);
      continue;
    }
    if (k == 0) return Io::closed;  // EOF: the worker is gone
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      const Io w = wait_for(fd, POLLIN, deadline);
      if (w != Io::ok) return w;
      continue;
    }
    return Io::closed;
  }
  return Io::ok;
}

std::string describe_exit(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* abbrev = sigabbrev_np(sig);
    return "the worker was killed by signal " + std::to_string(sig) +
           (abbrev ? " (SIG" + std::string(abbrev) + ")" : std::string());
  }
  if (WIFEXITED(status)) {
    return "the worker exited with status " + std::to_string(WEXITSTATUS(status));
  }
  return "the worker stopped";
}

}  // namespace

// ---- GuardedBackend ----

struct GuardedBackend::Trip {
  std::uint32_t kind = kKindDistance;
  std::span<const Capsule> capsules;  // sent as they are, or
  std::span<const PairIndex> pairs;   // (with capsules) the pairs of a distance trip
  bool gather = false;                // two capsules per pair, pairs renumbered
  double inflate_m = 0.0;
  std::span<DistanceResult> out;      // distance: one per pair
  bool intersects = true;             // intersects: the answer
};

GuardedBackend::GuardedBackend(std::unique_ptr<DistanceBackend> inner, double timeout_s)
    : inner_(std::move(inner)), capabilities_(inner_->capabilities()), timeout_s_(timeout_s) {
  if (!(timeout_s >= kMinGuardTimeout_s && timeout_s <= kMaxGuardTimeout_s)) {
    throw std::invalid_argument("GuardedBackend: time box outside its limits: " +
                                format_double(timeout_s));
  }
  start_worker();  // a failure here is reported by the first query
}

GuardedBackend::~GuardedBackend() { stop_worker(); }

std::unique_ptr<DistanceBackend> GuardedBackend::clone() const {
  return std::make_unique<GuardedBackend>(inner_->clone(), timeout_s_);
}

bool GuardedBackend::start_worker() {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) {
    fail("cannot create the worker's socket pair: " + std::string(std::strerror(errno)));
    return false;
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int e = errno;
    ::close(sv[0]);
    ::close(sv[1]);
    fail("cannot start the worker: fork: " + std::string(std::strerror(e)));
    return false;
  }
  if (pid == 0) {
    // The worker: only its socket (as fd 3) and stdin stay open; nothing of the parent's.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) _exit(0);
    if (::dup2(sv[1], 3) < 0) _exit(5);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) {
      ::dup2(null_fd, STDOUT_FILENO);
      ::dup2(null_fd, STDERR_FILENO);  // a library's assertion text; the parent names the signal
    }
    ::close_range(4, ~0U, 0);
    sigset_t all;
    sigfillset(&all);
    ::sigprocmask(SIG_UNBLOCK, &all, nullptr);
    ::signal(SIGINT, SIG_IGN);  // Ctrl-C is for the parent; the worker dies with it
    ::signal(SIGTERM, SIG_DFL);
    ::signal(SIGPIPE, SIG_IGN);
    const rlimit no_core{0, 0};
    ::setrlimit(RLIMIT_CORE, &no_core);
    try {
      worker_main(*inner_, 3);
    } catch (...) {
      _exit(4);
    }
  }
  ::close(sv[1]);
  const int flags = ::fcntl(sv[0], F_GETFL);
  ::fcntl(sv[0], F_SETFL, flags | O_NONBLOCK);
  pid_ = pid;
  fd_ = sv[0];
  return true;
}

void GuardedBackend::stop_worker() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    while (::waitpid(pid_, nullptr, 0) < 0 && errno == EINTR) {
    }
    pid_ = -1;
  }
}

void GuardedBackend::fail(const std::string& why) {
  ++failures_;
  if (last_failure_.empty()) last_failure_ = std::string(inner_->name()) + ": " + why;
}

bool GuardedBackend::round_trip(Trip& trip) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(timeout_s_));
  if (pid_ < 0 && !start_worker()) return false;

  RequestHeader h{};
  h.magic = kRequestMagic;
  h.kind = trip.kind;
  h.num_capsules = static_cast<std::uint32_t>(trip.gather ? 2 * trip.pairs.size()
                                                          : trip.capsules.size());
  h.num_pairs = static_cast<std::uint32_t>(trip.pairs.size());
  h.inflate_m = trip.inflate_m;
  h.seq = ++seq_;
  buffer_.clear();
  append(buffer_, h);
  if (trip.gather) {
    for (const PairIndex& p : trip.pairs) {
      append(buffer_, to_wire(trip.capsules[p.a]));
      append(buffer_, to_wire(trip.capsules[p.b]));
    }
    for (std::uint32_t i = 0; i < h.num_pairs; ++i) append(buffer_, WirePair{2 * i, 2 * i + 1});
  } else {
    for (const Capsule& c : trip.capsules) append(buffer_, to_wire(c));
    for (const PairIndex& p : trip.pairs) append(buffer_, WirePair{p.a, p.b});
  }

  const double t = timeout_s_;
  auto give_up = [&](Io io, const char* what) {
    std::string why;
    if (io == Io::timeout) {
      std::ostringstream seconds;
      seconds << t;  // 6 significant digits: the time box as the user gave it
      why = "no answer within the time box of " + seconds.str() + " s (" + what +
            "); the worker was killed";
      stop_worker();
    } else {
      // EOF or a broken socket: the worker died. Reap it (a dying process needs a moment to
      // become a zombie after its descriptors are closed), killing it if it lingers.
      int status = 0;
      pid_t got = 0;
      const auto reap_until = std::max(deadline, Clock::now() + std::chrono::milliseconds(200));
      while ((got = ::waitpid(pid_, &status, WNOHANG)) == 0 && Clock::now() < reap_until) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      if (got == pid_) {
        why = describe_exit(status);
        pid_ = -1;
      } else {
        why = std::string("the worker closed its socket (") + what + ")";
      }
      stop_worker();
    }
    fail(why);
    start_worker();  // ready for the next query
    return false;
  };

  Io io = send_all(fd_, buffer_.data(), buffer_.size(), deadline);
  if (io != Io::ok) return give_up(io, "sending the query");
  AnswerHeader a;
  io = recv_all(fd_, reinterpret_cast<unsigned char*>(&a), sizeof a, deadline);
  if (io != Io::ok) return give_up(io, "waiting for the answer");
  const std::uint32_t expected = trip.kind == kKindDistance ? h.num_pairs : 0;
  if (a.magic != kAnswerMagic || a.kind != h.kind || a.seq != h.seq || a.count != expected) {
    return give_up(Io::closed, "a garbled answer");
  }
  buffer_.resize(static_cast<std::size_t>(a.count) * sizeof(WireResult));
  io = recv_all(fd_, buffer_.data(), buffer_.size(), deadline);
  if (io != Io::ok) return give_up(io, "waiting for the answer");
  for (std::uint32_t i = 0; i < a.count; ++i) {
    if (!from_wire(load<WireResult>(buffer_.data() + i * sizeof(WireResult)), trip.out[i])) {
      return give_up(Io::closed, "a garbled answer");
    }
  }
  if (a.outcome != kAnswerOk) {
    a.detail[kDetailChars - 1] = '\0';
    fail("the backend threw: " + quoted_excerpt(a.detail));
    return false;
  }
  trip.intersects = a.intersects != 0;
  return true;
}

DistanceResult GuardedBackend::do_distance(const Capsule& a, const Capsule& b) {
  last_failure_.clear();
  const Capsule capsules[2] = {a, b};
  const PairIndex pair{0, 1};
  DistanceResult r;
  Trip trip;
  trip.capsules = capsules;
  trip.pairs = std::span<const PairIndex>(&pair, 1);
  trip.out = std::span<DistanceResult>(&r, 1);
  if (!round_trip(trip)) return DistanceResult{};
  return r;
}

bool GuardedBackend::do_intersects(const Capsule& a, const Capsule& b, double inflate_m) {
  last_failure_.clear();
  const Capsule capsules[2] = {a, b};
  Trip trip;
  trip.kind = kKindIntersects;
  trip.capsules = capsules;
  trip.inflate_m = inflate_m;
  if (!round_trip(trip)) return true;  // unknown is treated as contact
  return trip.intersects;
}

void GuardedBackend::do_distance_batch(std::span<const Capsule> capsules,
                                       std::span<const PairIndex> pairs,
                                       std::span<DistanceResult> out) {
  // Sizes and indices are checked by DistanceBackend::distance_batch.
  last_failure_.clear();
  for (std::size_t first = 0; first < pairs.size(); first += kGuardMaxPairsPerTrip) {
    const std::size_t n = std::min<std::size_t>(kGuardMaxPairsPerTrip, pairs.size() - first);
    Trip trip;
    trip.capsules = capsules;
    trip.pairs = pairs.subspan(first, n);
    trip.gather = capsules.size() > kGuardMaxCapsulesPerTrip;
    trip.out = out.subspan(first, n);
    if (!round_trip(trip)) {
      for (DistanceResult& r : trip.out) r = DistanceResult{};
    }
  }
}

void GuardedBackend::do_signed_distance_batch(const CapsuleBuffer& capsules,
                                              std::span<const PairIndex> pairs,
                                              std::span<double> distance_m) {
  lean_capsules_.resize(capsules.size());
  for (std::size_t i = 0; i < capsules.size(); ++i) lean_capsules_[i] = capsules.capsule(i);
  lean_results_.resize(pairs.size());
  do_distance_batch(lean_capsules_, pairs, lean_results_);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    distance_m[i] = lean_results_[i].ok() ? lean_results_[i].distance_m : DistanceResult::kNaN;
  }
}

std::string guard_failure(const DistanceBackend& backend) {
  const auto* g = dynamic_cast<const GuardedBackend*>(&backend);
  return g ? g->last_failure() : std::string();
}

void distance_batch_isolating_failures(
    DistanceBackend& backend, std::span<const Capsule> capsules, std::span<const PairIndex> pairs,
    std::span<DistanceResult> out,
    const std::function<void(std::size_t, const std::string&)>& on_failed) {
  backend.distance_batch(capsules, pairs, out);
  if (guard_failure(backend).empty()) return;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    out[i] = backend.distance(capsules[pairs[i].a], capsules[pairs[i].b]);
    const std::string failure = guard_failure(backend);
    if (!failure.empty() && on_failed) on_failed(i, failure);
  }
}

void register_guard(Registry& registry) {
  registry.set_guard([](std::unique_ptr<DistanceBackend> inner, const BackendOptions& options) {
    return std::make_unique<GuardedBackend>(std::move(inner), options.guard_timeout_s);
  });
}

}  // namespace capwatch
