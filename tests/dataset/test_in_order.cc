// InOrderCommit, the bookkeeping of a render job's frames in flight: frames
// finished out of order are committed in order, and a failure keeps exactly
// the frames before it, whatever order the workers finish in. Each test
// drives one schedule explicitly (the render-level test can only hope to
// meet the schedules that matter).
#include "sim/dataset/in_order.h"

#include <gtest/gtest.h>

#include "pipeline/core/parallel.h"

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>
#include <vector>

namespace cpsim::sim {
namespace {

struct Log {
  std::vector<long long> positions;
  std::vector<int> values;
};

InOrderCommit<int> Make(long long window, Log* log, long long throw_at = -1) {
  return InOrderCommit<int>(window, [log, throw_at](long long k, int&& v) {
    if (k == throw_at) throw std::runtime_error("commit failed");
    log->positions.push_back(k);
    log->values.push_back(v);
  });
}

TEST(InOrderCommit, CommitsInOrderWhateverTheFinishingOrder) {
  Log log;
  auto order = Make(8, &log);
  order.Finish(2, 20);
  order.Finish(3, 30);
  EXPECT_TRUE(log.positions.empty());  // 0 and 1 not finished
  order.Finish(0, 0);
  EXPECT_EQ(log.positions, (std::vector<long long>{0}));
  order.Finish(1, 10);
  EXPECT_EQ(log.positions, (std::vector<long long>{0, 1, 2, 3}));
  EXPECT_EQ(log.values, (std::vector<int>{0, 10, 20, 30}));
  EXPECT_EQ(order.Committed(), 4);
}

// The schedule CI met: frame 3 fails while frame 2, before it, is still
// being traced; frame 2 must still be committed, and nothing after 3.
TEST(InOrderCommit, AFailureKeepsTheFramesBeforeItThatFinishLater) {
  Log log;
  auto order = Make(8, &log);
  order.Finish(0, 0);
  order.Finish(1, 10);
  order.Finish(4, 40);  // finished before the failure: dropped by it
  order.Fail(3);
  EXPECT_FALSE(order.WaitToStart(5));
  EXPECT_TRUE(order.WaitToStart(2));
  order.Finish(2, 20);
  order.Finish(5, 50);  // finished after the failure: dropped
  EXPECT_EQ(log.positions, (std::vector<long long>{0, 1, 2}));
  EXPECT_EQ(order.Committed(), 3);
  // A lower failure afterwards lowers the stop; a higher one changes nothing.
  order.Fail(6);
  EXPECT_TRUE(order.WaitToStart(2));
  EXPECT_FALSE(order.WaitToStart(3));
}

TEST(InOrderCommit, ALowerFailureDropsTheFinishedFramesAboveIt) {
  Log log;
  auto order = Make(8, &log);
  order.Finish(2, 20);
  order.Finish(3, 30);
  order.Fail(5);
  order.Fail(1);
  order.Finish(0, 0);
  EXPECT_EQ(log.positions, (std::vector<long long>{0}));
  EXPECT_EQ(order.Committed(), 1);
}

// A commit that throws (an annotation that cannot be written) is the failure
// of its own position, also when another worker's Finish ran it; the
// worker's Fail of its already committed position changes nothing.
TEST(InOrderCommit, ACommitThatThrowsIsTheFailureOfItsPosition) {
  Log log;
  auto order = Make(8, &log, /*throw_at=*/2);
  order.Finish(2, 20);  // waits for 0 and 1
  order.Finish(3, 30);
  order.Finish(0, 0);
  EXPECT_THROW(order.Finish(1, 10), std::runtime_error);  // commits 1, then 2 throws
  order.Fail(1);
  EXPECT_EQ(log.positions, (std::vector<long long>{0, 1}));
  EXPECT_EQ(order.Committed(), 2);
  EXPECT_FALSE(order.WaitToStart(3));
  EXPECT_TRUE(order.WaitToStart(1));
}

// A position more than `window` ahead of the next commit waits for it, and a
// failure before it wakes it with false.
TEST(InOrderCommit, TheWindowHoldsPositionsBackUntilCommitsOrAFailure) {
  Log log;
  auto order = Make(2, &log);
  EXPECT_TRUE(order.WaitToStart(1));  // within the window: no wait
  std::atomic<int> started{-1};
  std::thread ahead([&] { started = order.WaitToStart(2) ? 1 : 0; });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(started.load(), -1);  // 2 >= 0 + window: held back
  order.Finish(0, 0);
  ahead.join();
  EXPECT_EQ(started.load(), 1);

  std::atomic<int> far{-1};
  std::thread beyond([&] { far = order.WaitToStart(5) ? 1 : 0; });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(far.load(), -1);
  order.Fail(3);
  beyond.join();
  EXPECT_EQ(far.load(), 0);
}

// Many schedules through ParallelFor, as RenderFrames uses it: workers that
// take uneven times, one position failing; the committed positions are
// exactly those before it, in order, every time, and the failure reaches the
// caller.
TEST(InOrderCommit, UnderParallelForTheCommittedPositionsAreThoseBeforeTheFailure) {
  for (int trial = 0; trial < 40; ++trial) {
    const long long n = 24, fail_at = trial % 2 ? -1 : 3 + trial % 17;
    std::vector<long long> committed;
    InOrderCommit<long long> order(4 * 3, [&](long long k, long long&& v) {
      EXPECT_EQ(k, v);
      committed.push_back(k);
    });
    auto run = [&] {
      ParallelFor(n, 3, [&](long long k) {
        if (!order.WaitToStart(k)) return;
        try {
          // Uneven work: later positions often end before earlier ones.
          std::this_thread::sleep_for(std::chrono::microseconds(((k * 7919 + trial * 104729) % 13) * 150));
          if (k == fail_at) throw std::runtime_error("frame failed");
          order.Finish(k, static_cast<long long>(k));
        } catch (...) {
          order.Fail(k);
          throw;
        }
      });
    };
    if (fail_at < 0) {
      run();
    } else {
      EXPECT_THROW(run(), std::runtime_error);
    }
    const long long expected = fail_at < 0 ? n : fail_at;
    ASSERT_EQ(static_cast<long long>(committed.size()), expected) << "trial " << trial;
    for (long long k = 0; k < expected; ++k) EXPECT_EQ(committed[static_cast<size_t>(k)], k);
  }
}

}  // namespace
}  // namespace cpsim::sim
