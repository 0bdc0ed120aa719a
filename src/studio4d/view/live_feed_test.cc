// LiveFeed: the newest model wins, only a few are kept, waiting ends at a
// publication, a timeout or the end of the stream.
#include "studio4d/view/live_feed.h"

#include <thread>

#include <gtest/gtest.h>

namespace studio4d::view {
namespace {

using std::chrono::milliseconds;

TEST(LiveFeedTest, GivesTheNewestModelAndKeepsOnlyAFew) {
  LiveFeed feed("{}", /*keep=*/2);
  EXPECT_FALSE(feed.WaitNewer(0, milliseconds(1)).has_value());
  for (int i = 0; i < 5; ++i) feed.Publish(10 + i, 0.04 * i, "glb" + std::to_string(i));
  EXPECT_EQ(feed.published(), 5);
  const std::optional<LiveFrame> newest = feed.WaitNewer(0, milliseconds(1));
  ASSERT_TRUE(newest.has_value());
  EXPECT_EQ(newest->sequence, 5);
  EXPECT_EQ(newest->index, 14);
  EXPECT_EQ(*newest->glb, "glb4");
  EXPECT_FALSE(feed.WaitNewer(5, milliseconds(1)).has_value());
  EXPECT_NE(feed.StateJson().find("\"index\":14"), std::string::npos) << feed.StateJson();
}

TEST(LiveFeedTest, AWaitEndsWithAPublicationOrTheEnd) {
  LiveFeed feed("{}");
  std::thread producer([&feed] {
    std::this_thread::sleep_for(milliseconds(50));
    feed.Publish(3, 0.12, "glb");
  });
  const auto start = std::chrono::steady_clock::now();
  const std::optional<LiveFrame> frame = feed.WaitNewer(0, milliseconds(5000));
  producer.join();
  ASSERT_TRUE(frame.has_value());
  EXPECT_EQ(frame->index, 3);
  EXPECT_LT(std::chrono::steady_clock::now() - start, milliseconds(4000));

  std::thread finisher([&feed] {
    std::this_thread::sleep_for(milliseconds(50));
    feed.Finish();
  });
  EXPECT_FALSE(feed.WaitNewer(1, milliseconds(5000)).has_value());
  finisher.join();
  EXPECT_TRUE(feed.finished());
}

}  // namespace
}  // namespace studio4d::view
