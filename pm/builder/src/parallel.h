// The builder's only threading: independent items spread over std::threads. Each item writes
// its own slot, so the result does not depend on the thread count.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace pm::detail {

// `requested` threads, or every hardware thread for 0.
inline int thread_count(int requested) {
  if (requested > 0) return requested;
  return int(std::max(1u, std::thread::hardware_concurrency()));
}

// Calls f(i, worker) for every i in [0, n), worker in [0, threads) naming the calling thread's
// slot for scratch space. The caller's thread is worker 0. The first exception thrown by any
// item is rethrown here once every thread has stopped.
template <class F>
void parallel_for(std::size_t n, int threads, F&& f) {
  threads = int(std::min<std::size_t>(std::max(threads, 1), std::max<std::size_t>(n, 1)));
  if (threads == 1) {
    for (std::size_t i = 0; i < n; ++i) f(i, 0);
    return;
  }
  const std::size_t chunk = std::max<std::size_t>(1, n / (std::size_t(threads) * 16));
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](int worker) {
    try {
      for (;;) {
        const std::size_t begin = next.fetch_add(chunk);
        if (begin >= n) return;
        for (std::size_t i = begin; i < std::min(n, begin + chunk); ++i) f(i, worker);
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(error_mutex);
      if (!error) error = std::current_exception();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(work, w);
  work(0);
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace pm::detail
