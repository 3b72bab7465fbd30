// The queue between track_video's decoding thread and its tracking thread: a bounded FIFO
// of frames that carries the decoder's exception across and lets either side stop early.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <mutex>
#include <opencv2/core.hpp>

namespace feri {

class FrameQueue {
 public:
  explicit FrameQueue(size_t cap) : cap_(cap) {}
  bool push(cv::Mat m) {
    std::unique_lock lk(mu_);
    cv_.wait(lk, [&] { return q_.size() < cap_ || stop_; });
    if (stop_) return false;
    q_.push_back(std::move(m));
    cv_.notify_all();
    return true;
  }
  // False at the end; rethrows the producer's exception.
  bool pop(cv::Mat& m) {
    std::unique_lock lk(mu_);
    cv_.wait(lk, [&] { return !q_.empty() || done_; });
    if (!q_.empty()) {
      m = std::move(q_.front());
      q_.pop_front();
      cv_.notify_all();
      return true;
    }
    if (err_) std::rethrow_exception(err_);
    return false;
  }
  void finish(std::exception_ptr e = nullptr) {
    std::lock_guard lk(mu_);
    done_ = true;
    err_ = e;
    cv_.notify_all();
  }
  void stop() {
    std::lock_guard lk(mu_);
    stop_ = true;
    cv_.notify_all();
  }

 private:
  size_t cap_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<cv::Mat> q_;
  bool done_ = false, stop_ = false;
  std::exception_ptr err_;
};

}  // namespace feri
