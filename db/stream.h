#pragma once
/// \file Internal: many producers and one consumer over a bounded queue. Workers
/// make items (the costly part: scans, fitting, compression) in parallel; the
/// calling thread consumes them one at a time (the single database writer), so
/// memory stays bounded by `capacity` items whatever the count.

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace sartor::db::detail {

/// \brief Call make(i) for i in [0, count) on `jobs` worker threads and consume(item)
/// for each result on the calling thread, in completion order. make should catch
/// its own errors and return them as items; an exception from make or consume
/// stops the workers and is rethrown here once they have finished.
template <typename Item>
void stream_items(std::size_t count, unsigned jobs, std::size_t capacity,
                  const std::function<Item(std::size_t)>& make,
                  const std::function<void(Item&&)>& consume) {
  if (count == 0) return;
  jobs = std::max(1u, std::min<unsigned>(jobs, static_cast<unsigned>(count)));
  capacity = std::max<std::size_t>(capacity, 1);
  std::mutex m;
  std::condition_variable not_full, not_empty;
  std::deque<Item> queue;
  std::atomic<std::size_t> next{0};
  bool stop = false;
  unsigned running = jobs;
  std::exception_ptr worker_error;

  auto worker = [&] {
    for (;;) {
      {
        std::lock_guard lock(m);
        if (stop) break;
      }
      const std::size_t i = next++;
      if (i >= count) break;
      try {
        Item item = make(i);
        std::unique_lock lock(m);
        not_full.wait(lock, [&] { return stop || queue.size() < capacity; });
        if (stop) break;
        queue.push_back(std::move(item));
        not_empty.notify_one();
      } catch (...) {
        std::lock_guard lock(m);
        if (!worker_error) worker_error = std::current_exception();
        stop = true;
        not_full.notify_all();
        break;
      }
    }
    std::lock_guard lock(m);
    --running;
    not_empty.notify_all();
  };
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < jobs; ++t) pool.emplace_back(worker);

  std::exception_ptr consumer_error;
  for (;;) {
    std::unique_lock lock(m);
    not_empty.wait(lock, [&] { return !queue.empty() || running == 0; });
    if (queue.empty()) break;
    Item item = std::move(queue.front());
    queue.pop_front();
    not_full.notify_one();
    lock.unlock();
    try {
      consume(std::move(item));
    } catch (...) {
      consumer_error = std::current_exception();
      std::lock_guard l2(m);
      stop = true;
      not_full.notify_all();
      break;
    }
  }
  for (auto& t : pool) t.join();
  if (consumer_error) std::rethrow_exception(consumer_error);
  if (worker_error) std::rethrow_exception(worker_error);
}

}  // namespace sartor::db::detail
