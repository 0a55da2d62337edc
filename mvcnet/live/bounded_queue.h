// A queue between two pipeline stages with a fixed capacity, so that memory stays bounded
// however long a stream runs. The producer either waits for room (push: what is never
// skipped, tracking) or is told there is none (try_push: what may be skipped, labels).
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <mutex>
#include <optional>
#include <stdexcept>

namespace mvcnet::live {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(size_t capacity) : capacity_(capacity) {
    if (capacity < 1) throw std::invalid_argument("BoundedQueue: capacity must be at least 1");
  }

  // Waits while the queue is full; false (and `item` dropped) once it is closed.
  bool push(T item) {
    std::unique_lock<std::mutex> lock(mutex_);
    not_full_.wait(lock, [&] { return closed_ || items_.size() < capacity_; });
    if (closed_) return false;
    add(std::move(item));
    lock.unlock();
    not_empty_.notify_one();
    return true;
  }

  // Never waits: false when the queue is full or closed (`item` is left as it was).
  bool try_push(T& item) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (closed_ || items_.size() >= capacity_) return false;
    add(std::move(item));
    lock.unlock();
    not_empty_.notify_one();
    return true;
  }

  // The newest queued item for which `pred` holds, taken out (to make room for a more
  // important one); nullopt when there is none.
  template <typename Pred>
  std::optional<T> take_newest_if(Pred pred) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = items_.rbegin(); it != items_.rend(); ++it)
      if (pred(*it)) {
        T out = std::move(*it);
        items_.erase(std::next(it).base());
        not_full_.notify_one();
        return out;
      }
    return std::nullopt;
  }

  // Waits for an item; nullopt once the queue is closed and empty.
  std::optional<T> pop() {
    std::unique_lock<std::mutex> lock(mutex_);
    not_empty_.wait(lock, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return std::nullopt;
    T out = std::move(items_.front());
    items_.pop_front();
    lock.unlock();
    not_full_.notify_one();
    return out;
  }

  // No more pushes; pop() drains what is queued, then returns nullopt.
  void close() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
    }
    not_full_.notify_all();
    not_empty_.notify_all();
  }

  size_t size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return items_.size();
  }
  size_t peak() const {  // the most items it ever held at once
    std::lock_guard<std::mutex> lock(mutex_);
    return peak_;
  }
  size_t capacity() const { return capacity_; }

 private:
  void add(T item) {
    items_.push_back(std::move(item));
    if (items_.size() > peak_) peak_ = items_.size();
  }
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
  std::deque<T> items_;
  size_t peak_ = 0;
  bool closed_ = false;
};

}  // namespace mvcnet::live
