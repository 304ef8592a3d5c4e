#include <gtest/gtest.h>

#include <numeric>

#include "cluster/mpi_world.h"

namespace igev::cluster {
namespace {

TEST(AssignByCost, OneRankOwnsEverything) {
  EXPECT_EQ(AssignByCost({3, 1, 2}, 1), (std::vector<int>{0, 0, 0}));
}

TEST(AssignByCost, LongestJobsFirstToTheLeastLoadedRank) {
  // Order 0 (5), 3 (4), 1 (3), 2 (3), 4 (1): 0 -> r0, 3 -> r1, 1 -> r1 (4 < 5), 2 -> r0 (5 < 7),
  // 4 -> r1 (7 < 8): loads 8 and 8.
  EXPECT_EQ(AssignByCost({5, 3, 3, 4, 1}, 2), (std::vector<int>{0, 1, 0, 1, 1}));
}

TEST(AssignByCost, BalancesEqualViewsAndKeepsEveryRankBusy) {
  const std::vector<double> costs(10, 1.0);
  const std::vector<int> owner = AssignByCost(costs, 3);
  std::vector<int> count(3, 0);
  for (int r : owner) ++count[r];
  EXPECT_EQ(count, (std::vector<int>{4, 3, 3}));
  // More ranks than jobs: the jobs still go to distinct ranks.
  EXPECT_EQ(AssignByCost({1, 1}, 4), (std::vector<int>{0, 1}));
}

TEST(AssignByCost, RejectsNoRanks) { EXPECT_THROW(AssignByCost({1}, 0), std::invalid_argument); }

TEST(ProcessGroup, PlainRunIsAGroupOfOne) {
  // ctest does not start this under mpirun, so World() is the group of one whatever the build.
  ProcessGroup& world = World();
  EXPECT_EQ(world.rank(), 0);
  EXPECT_EQ(world.size(), 1);
  std::vector<int64_t> v = {1, 2};
  world.AllreduceSum(&v);
  EXPECT_EQ(v, (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(world.GatherStrings("a", 0), (std::vector<std::string>{"a"}));
  EXPECT_EQ(world.Broadcast("b", 0), "b");
}

}  // namespace
}  // namespace igev::cluster
