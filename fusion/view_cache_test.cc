#include "fusion/view_cache.h"

#include <gtest/gtest.h>

#include <vector>

namespace igev::fusion {
namespace {

std::shared_ptr<const ViewMaps> MakeMaps(int index, std::vector<int>* loads) {
  loads->push_back(index);
  auto maps = std::make_shared<ViewMaps>();
  maps->depth = cv::Mat(10, 10, CV_32FC1, cv::Scalar(index));  // 400 bytes
  return maps;
}

TEST(ViewCache, EvictsLeastRecentlyUsedByCount) {
  std::vector<int> loads;
  ViewCache cache([&](int i) { return MakeMaps(i, &loads); }, 2, 1 << 20);
  cache.Get(0);
  cache.Get(1);
  cache.Get(0);  // hit; 1 is now the oldest
  cache.Get(2);  // evicts 1
  cache.Get(0);  // hit
  cache.Get(1);  // reload
  EXPECT_EQ(loads, (std::vector<int>{0, 1, 2, 1}));
  const ViewCacheStats stats = cache.stats();
  EXPECT_EQ(stats.hits, 2);
  EXPECT_EQ(stats.misses, 4);
  EXPECT_EQ(stats.evictions, 2);
  EXPECT_EQ(stats.peak_entries, 2);
}

TEST(ViewCache, EvictsByBytesButKeepsTheNewestEntry) {
  std::vector<int> loads;
  ViewCache cache([&](int i) { return MakeMaps(i, &loads); }, 100, 900);  // room for two 400-byte maps
  for (int i = 0; i < 5; ++i) cache.Get(i);
  EXPECT_LE(cache.stats().peak_bytes, 900);
  EXPECT_EQ(cache.stats().evictions, 3);
  ViewCache tiny([&](int i) { return MakeMaps(i, &loads); }, 100, 10);  // smaller than one map
  EXPECT_FLOAT_EQ(tiny.Get(7)->depth.at<float>(0, 0), 7.0f);
  EXPECT_EQ(tiny.stats().peak_entries, 1);
}

TEST(ViewCache, HandedOutMapsSurviveEviction) {
  std::vector<int> loads;
  ViewCache cache([&](int i) { return MakeMaps(i, &loads); }, 1, 1 << 20);
  std::shared_ptr<const ViewMaps> first = cache.Get(3);
  cache.Get(4);  // evicts 3 from the cache
  EXPECT_FLOAT_EQ(first->depth.at<float>(5, 5), 3.0f);
  EXPECT_EQ(cache.stats().evictions, 1);
}

}  // namespace
}  // namespace igev::fusion
