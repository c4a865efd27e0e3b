#pragma once
// The one thread pool of capwatch: items 0..count-1 handed out one at a time to `threads` threads
// (the calling thread is one of them), each with its own state, so that nothing is shared but the
// item counter. The first exception stops the hand-out and is rethrown on the calling thread.

#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace capwatch {

/// make_state() -> S, called once on each thread; fn(S&, item); done(item) or done() after each
/// finished item (from any thread; it must be thread safe).
template <class MakeState, class Fn, class Done>
void parallel_for(std::size_t count, std::size_t threads, MakeState make_state, Fn fn, Done done) {
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto body = [&] {
    try {
      auto state = make_state();
      for (std::size_t i = next++; i < count; i = next++) {
        fn(state, i);
        if constexpr (std::is_invocable_v<Done&, std::size_t>) {
          done(i);
        } else {
          done();
        }
      }
    } catch (...) {
      std::lock_guard lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      next = count;
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads && t < count; ++t) pool.emplace_back(body);
  body();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace capwatch
