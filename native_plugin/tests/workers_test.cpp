// core/workers.hpp: every index of a run exactly once, two at once on two threads; a job's exception
// reaches the caller only after every index is done; one thread runs everything in the caller.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/workers.hpp"

namespace vrp {
namespace {

TEST(Workers, EveryIndexRunsOnceRoundAfterRound) {
  Workers workers(3);
  EXPECT_EQ(workers.threads(), 3);
  for (size_t count : {0, 1, 2, 7, 64}) {
    std::vector<std::atomic<int>> runs(count);
    workers.run(count, [&](size_t i) { ++runs[i]; });
    for (size_t i = 0; i < count; ++i) EXPECT_EQ(runs[i].load(), 1) << "index " << i << " of " << count;
  }
}

TEST(Workers, TwoIndicesRunAtOnceOnTwoThreads) {
  Workers workers(2);
  std::atomic<bool> second_started{false};
  std::atomic<bool> waited{false};
  std::thread::id ids[2];
  workers.run(2, [&](size_t i) {
    ids[i] = std::this_thread::get_id();
    if (i == 1) second_started = true;
    if (i == 0) {  // index 1 starts while index 0 still runs: another thread took it
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
      while (!second_started && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
      waited = second_started.load();
    }
  });
  EXPECT_TRUE(waited);
  EXPECT_NE(ids[0], ids[1]);
}

TEST(Workers, AJobsExceptionReachesTheCallerAfterEveryIndexIsDone) {
  Workers workers(2);
  std::atomic<int> done{0};
  EXPECT_THROW(workers.run(8, [&](size_t i) {
                 if (i == 1) throw std::runtime_error("prop 1 failed");
                 std::this_thread::sleep_for(std::chrono::microseconds(200));
                 ++done;
               }),
               std::runtime_error);
  EXPECT_EQ(done.load(), 7);
  std::atomic<int> again{0};
  workers.run(4, [&](size_t) { ++again; });  // the next run is unaffected
  EXPECT_EQ(again.load(), 4);
}

TEST(Workers, OneThreadRunsEveryIndexInTheCaller) {
  Workers workers(1);
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<size_t> order;
  workers.run(5, [&](size_t i) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    order.push_back(i);
  });
  EXPECT_EQ(order, (std::vector<size_t>{0, 1, 2, 3, 4}));
}

}  // namespace
}  // namespace vrp
