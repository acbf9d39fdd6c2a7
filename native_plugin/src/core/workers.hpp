// A few persistent threads that, with the calling thread, run one job over the indices of a
// count, each index once (the tracker's props of a frame). The first exception a job throws is
// rethrown to the caller once every index is done, so a failing prop never leaves one running.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace vrp {

class Workers {
 public:
  // threads: in all, the caller's included (1 or less: every index runs on the calling thread).
  explicit Workers(int threads);
  ~Workers();
  Workers(const Workers&) = delete;
  Workers& operator=(const Workers&) = delete;

  // job(i) for every i in [0, count), returning when all are done. Not reentrant: one run at a time.
  void run(size_t count, const std::function<void(size_t)>& job);
  int threads() const { return static_cast<int>(threads_.size()) + 1; }

 private:
  void work();   // a thread's loop: each round, take indices until none are left
  void drain();  // take indices of the current round until none are left

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable start_, done_;
  const std::function<void(size_t)>* job_ = nullptr;
  size_t count_ = 0;
  std::atomic<size_t> next_{0};
  size_t busy_ = 0;      // threads not yet through the current round
  uint64_t round_ = 0;
  bool stopping_ = false;
  std::exception_ptr error_;
};

}  // namespace vrp
