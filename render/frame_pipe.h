// A one-frame pipeline: `work` runs on each submitted frame on a thread of its own, one
// frame behind the caller, so that the caller makes frame N+1 while frame N is worked on
// (the video writers encode on it while the renderer warps the next frame).
//  - submit() copies the frame into the pipe's buffer and returns as soon as the worker
//    has taken the previous one: at most two frames are held (one waiting, one worked on).
//  - An exception thrown by `work` stops the pipe: every later submit() and close() throws
//    it again, and later frames are not worked on.
//  - close() waits for the frames submitted so far, then stops; the destructor stops
//    without working on a frame still waiting (the output is being abandoned).
#pragma once

#include <opencv2/core.hpp>

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

namespace feri::render {

class FramePipe {
 public:
  explicit FramePipe(std::function<void(const cv::Mat&)> work) : work_(std::move(work)), worker_([this] { run(); }) {}
  ~FramePipe() { stop(true); }
  FramePipe(const FramePipe&) = delete;
  FramePipe& operator=(const FramePipe&) = delete;

  void submit(const cv::Mat& frame) {
    {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [this] { return !waiting_ || error_; });
      rethrow();
    }
    frame.copyTo(next_);  // the worker touches next_ only while a frame is waiting
    {
      std::lock_guard lock(mutex_);
      waiting_ = true;
    }
    changed_.notify_all();
  }

  void close() {
    stop(false);
    std::lock_guard lock(mutex_);
    rethrow();
  }

 private:
  void rethrow() {  // with mutex_ held
    if (error_) std::rethrow_exception(error_);
  }

  void stop(bool drop_waiting) {
    {
      std::lock_guard lock(mutex_);
      closing_ = true;
      if (drop_waiting) waiting_ = false;
    }
    changed_.notify_all();
    if (worker_.joinable()) worker_.join();
  }

  void run() {
    bool failed = false;
    for (;;) {
      {
        std::unique_lock lock(mutex_);
        changed_.wait(lock, [this] { return waiting_ || closing_; });
        if (!waiting_) return;
        std::swap(next_, current_);
        waiting_ = false;
      }
      changed_.notify_all();
      if (failed) continue;
      try {
        work_(current_);
      } catch (...) {
        failed = true;
        std::lock_guard lock(mutex_);
        error_ = std::current_exception();
        changed_.notify_all();
      }
    }
  }

  std::function<void(const cv::Mat&)> work_;
  std::mutex mutex_;
  std::condition_variable changed_;
  cv::Mat next_, current_;
  bool waiting_ = false, closing_ = false;
  std::exception_ptr error_;
  std::thread worker_;  // last: started once everything it uses exists
};

}  // namespace feri::render
