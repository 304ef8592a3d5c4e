#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "cluster/mpi_world.h"

namespace igev::cluster {

std::vector<int> AssignByCost(const std::vector<double>& costs, int num_ranks) {
  if (num_ranks < 1) throw std::invalid_argument("AssignByCost: num_ranks must be >= 1");
  std::vector<int> order(costs.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return costs[a] > costs[b]; });
  std::vector<double> load(num_ranks, 0.0);
  std::vector<int> owner(costs.size(), 0);
  for (int job : order) {
    const int r = static_cast<int>(std::min_element(load.begin(), load.end()) - load.begin());
    owner[job] = r;
    load[r] += costs[job];
  }
  return owner;
}

}  // namespace igev::cluster
