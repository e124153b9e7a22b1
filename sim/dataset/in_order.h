// Items finished out of order by several workers, committed in order: the
// bookkeeping of a render job's frames in flight (sim/dataset/render_job.cc).
#pragma once

#include <condition_variable>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <utility>

namespace cpsim::sim {

// Positions 0, 1, ... are claimed in increasing order (ParallelFor's order),
// finished in any order, and committed in order: Finish(k) commits k and
// every finished position after it once all positions before k are
// committed. A failure at position f stops the positions after f (they do not
// start, and a finished one is dropped uncommitted) and lets every position
// before f run to its end and be committed, so the committed positions are
// exactly 0 .. f-1 whatever the schedule. Thread-safe.
template <typename T>
class InOrderCommit {
 public:
  // `window`: a position waits before starting more than `window` positions
  // ahead of the next one to commit (bounded memory); at least 1.
  InOrderCommit(long long window, std::function<void(long long, T&&)> commit)
      : window_(window < 1 ? 1 : window), commit_(std::move(commit)) {}

  // Blocks until position k may start; false when a position before it has
  // failed (k must not start).
  bool WaitToStart(long long k) {
    std::unique_lock<std::mutex> lock(mutex_);
    turn_.wait(lock, [&] { return k > failed_ || k < next_ + window_; });
    return k < failed_;
  }

  // Position k has finished: commits it and the finished positions that follow
  // it in order, unless a position before it failed. The commits run under
  // the lock, in position order; one that throws is the failure of its
  // position (as Fail) and the exception propagates.
  void Finish(long long k, T&& value) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (k >= failed_) return;
    ready_.emplace(k, std::move(value));
    while (!ready_.empty() && ready_.begin()->first == next_) {
      auto node = ready_.extract(ready_.begin());
      try {
        commit_(node.key(), std::move(node.mapped()));
      } catch (...) {
        FailLocked(next_);
        turn_.notify_all();
        throw;
      }
      ++next_;
    }
    turn_.notify_all();
  }

  // Position k has failed: the positions after it stop, those before it go on.
  // A committed position cannot fail (k < Committed() is ignored: its
  // exception came from committing a later position, already recorded).
  void Fail(long long k) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      FailLocked(k);
    }
    turn_.notify_all();
  }

  // The number of positions committed.
  long long Committed() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return next_;
  }

 private:
  void FailLocked(long long k) {
    if (k < next_ || k >= failed_) return;
    failed_ = k;
    ready_.erase(ready_.upper_bound(k), ready_.end());
  }

  const long long window_;
  const std::function<void(long long, T&&)> commit_;
  mutable std::mutex mutex_;
  std::condition_variable turn_;
  long long next_ = 0;                                        // the next position to commit
  long long failed_ = std::numeric_limits<long long>::max();  // the lowest failed position
  std::map<long long, T> ready_;                              // finished, not yet committed
};

}  // namespace cpsim::sim
