// Executors the server owns: navigation and storage work never runs on
// gRPC's reaction threads.
//
// ThreadPool: N worker threads draining one FIFO queue.
// Strand: runs the tasks posted to it one at a time, in order, on a pool
//   (one per stream: a session's batches are applied serially without a
//   thread of its own).
// Timer: runs tasks at a deadline on its own thread (idle-session reaper,
//   paced track playback); tasks should be short or post to a pool.
//
// All classes are thread-safe. Destructors stop accepting work, finish what
// is queued and join.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace seamnav::server {

using Task = std::function<void()>;

class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  void Post(Task task);
  // Tasks queued but not started.
  size_t queued() const;

 private:
  void Run();

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<Task> queue_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

class Strand : public std::enable_shared_from_this<Strand> {
 public:
  explicit Strand(ThreadPool* pool) : pool_(pool) {}
  void Post(Task task);

 private:
  void Drain();

  ThreadPool* pool_;
  std::mutex mu_;
  std::deque<Task> queue_;
  bool running_ = false;
};

class Timer {
 public:
  Timer();
  ~Timer();
  using Clock = std::chrono::steady_clock;
  void At(Clock::time_point when, Task task);
  void After(std::chrono::nanoseconds delay, Task task) {
    At(Clock::now() + delay, std::move(task));
  }

 private:
  void Run();

  std::mutex mu_;
  std::condition_variable cv_;
  std::multimap<Clock::time_point, Task> tasks_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace seamnav::server
