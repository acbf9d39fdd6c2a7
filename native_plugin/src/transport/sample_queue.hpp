// The queue behind a subscriber in queue mode: zenoh's thread pushes, the caller's thread pops.
// Bounded: when full, the oldest sample goes (and is counted), so a stalled reader never grows memory.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

namespace vrp::transport {

struct Sample {
  std::string key;
  std::vector<uint8_t> data;
  int64_t received_time_ns = 0;
};

class SampleQueue {
 public:
  explicit SampleQueue(size_t capacity) : capacity_(capacity ? capacity : 1) {}

  void push(Sample s) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (queue_.size() >= capacity_) {
        queue_.pop_front();
        ++dropped_;
      }
      queue_.push_back(std::move(s));
    }
    ready_.notify_one();
  }

  // Runs `use(front)` on the oldest sample once one is there (or the timeout passes: returns
  // false). `use` returns whether the sample was consumed and can be removed.
  template <typename Use>
  bool with_front(std::chrono::milliseconds timeout, Use&& use) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!ready_.wait_for(lock, timeout, [&] { return !queue_.empty(); })) return false;
    if (use(queue_.front(), dropped_)) queue_.pop_front();
    return true;
  }

 private:
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Sample> queue_;
  size_t capacity_;
  uint64_t dropped_ = 0;
};

}  // namespace vrp::transport
