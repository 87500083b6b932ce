#include <gtest/gtest.h>

#include <chrono>
#include <vector>

#include "liod/runtime/failure_episodes.hpp"

namespace {

using liod::runtime::FailureEpisodes;
using std::chrono::milliseconds;

TEST(FailureEpisodes, BackOffDoublesUpToTheBoundWithinAnEpisode) {
  FailureEpisodes f(milliseconds(10), milliseconds(1000));
  EXPECT_FALSE(f.failing());
  EXPECT_EQ(f.last_error(), "");
  std::vector<long> waits;
  for (int i = 0; i < 10; ++i) waits.push_back(static_cast<long>(f.on_failure("e").count()));
  EXPECT_EQ(waits, (std::vector<long>{10, 20, 40, 80, 160, 320, 640, 1000, 1000, 1000}));
  EXPECT_EQ(f.failures(), 10U);
  EXPECT_EQ(f.episodes(), 1U);
  EXPECT_TRUE(f.failing());
}

TEST(FailureEpisodes, SuccessEndsTheEpisodeAndResetsTheWait) {
  FailureEpisodes f(milliseconds(10), milliseconds(1000));
  (void)f.on_failure("recvmmsg(): Bad file descriptor");
  (void)f.on_failure("recvmmsg(): Bad file descriptor");
  f.on_success();
  EXPECT_FALSE(f.failing());
  f.on_success();  // successes without failures change nothing
  EXPECT_EQ(f.episodes(), 1U);
  EXPECT_EQ(f.on_failure("recvmmsg(): Connection refused"), milliseconds(10));
  EXPECT_EQ(f.failures(), 3U);
  EXPECT_EQ(f.episodes(), 2U);
  EXPECT_EQ(f.last_error(), "recvmmsg(): Connection refused");
}

TEST(FailureEpisodes, MaxBelowFirstWaitsFirst) {
  FailureEpisodes f(milliseconds(50), milliseconds(5));
  EXPECT_EQ(f.on_failure("e"), milliseconds(50));
  EXPECT_EQ(f.on_failure("e"), milliseconds(50));
}

}  // namespace
