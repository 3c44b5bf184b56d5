#include "db/stream.h"

#include <gtest/gtest.h>

#include <atomic>
#include <set>
#include <stdexcept>

namespace sartor::db::detail {
namespace {

TEST(Stream, consumes_every_item_once_on_the_calling_thread) {
  const auto caller = std::this_thread::get_id();
  std::set<std::size_t> seen;
  std::atomic<int> in_queue_max{0}, made{0}, consumed{0};
  std::function<std::size_t(std::size_t)> make = [&](std::size_t i) {
    const int ahead = ++made - consumed;
    int m = in_queue_max;
    while (ahead > m && !in_queue_max.compare_exchange_weak(m, ahead)) {
    }
    return i * 3;
  };
  std::function<void(std::size_t&&)> consume = [&](std::size_t&& v) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    EXPECT_TRUE(seen.insert(v).second);
    ++consumed;
  };
  stream_items<std::size_t>(500, 3, 4, make, consume);
  EXPECT_EQ(seen.size(), 500u);
  EXPECT_EQ(*seen.rbegin(), 499u * 3);
  // Bounded: at most capacity queued plus one item in each worker's hands.
  EXPECT_LE(in_queue_max, 4 + 3 + 1);
}

TEST(Stream, a_consumer_error_stops_the_workers_and_is_rethrown) {
  std::atomic<int> made{0};
  std::function<int(std::size_t)> make = [&](std::size_t i) {
    ++made;
    return int(i);
  };
  int consumed = 0;
  std::function<void(int&&)> consume = [&](int&&) {
    if (++consumed == 5) throw std::runtime_error("disk full");
  };
  EXPECT_THROW(stream_items<int>(100000, 2, 2, make, consume), std::runtime_error);
  EXPECT_LT(made, 100);  // stopped soon, not run to the end
}

TEST(Stream, a_worker_error_is_rethrown_after_the_others_finish) {
  std::function<int(std::size_t)> make = [](std::size_t i) {
    if (i == 7) throw std::logic_error("bad item");
    return int(i);
  };
  std::function<void(int&&)> consume = [](int&&) {};
  EXPECT_THROW(stream_items<int>(50, 2, 2, make, consume), std::logic_error);
}

}  // namespace
}  // namespace sartor::db::detail
