// Alpha-expansion against exhaustive search on tiny random problems; the
// grouped problem against the one it groups.
#include "studio4d/texture/labeling.h"

#include <algorithm>
#include <limits>
#include <random>

#include <cstdio>

#include <gtest/gtest.h>

namespace studio4d::texture {
namespace {

LabelingProblem RandomProblem(int nodes, int labels, double edge_probability,
                              double infeasible_probability, std::mt19937* rng) {
  LabelingProblem p;
  p.num_nodes = nodes;
  p.num_labels = labels;
  std::uniform_int_distribution<int> cost(0, 100);
  std::uniform_real_distribution<double> unit(0, 1);
  for (int n = 0; n < nodes; ++n) {
    bool any = false;
    for (int l = 0; l < labels; ++l) {
      const bool infeasible = unit(*rng) < infeasible_probability;
      p.data.push_back(infeasible ? kInfeasible : cost(*rng));
      any |= !infeasible;
    }
    if (!any) p.data[n * labels] = cost(*rng);  // every node needs one label
  }
  for (int a = 0; a < nodes; ++a) {
    for (int b = a + 1; b < nodes; ++b) {
      if (unit(*rng) < edge_probability) {
        p.edges.push_back({a, b});
        p.weights.push_back(cost(*rng) / 2);
      }
    }
  }
  return p;
}

// The lowest energy over all labellings.
int64_t ExhaustiveMinimum(const LabelingProblem& p) {
  std::vector<int> labels(p.num_nodes, 0);
  int64_t best = std::numeric_limits<int64_t>::max();
  while (true) {
    best = std::min(best, LabelingEnergy(p, labels));
    int i = 0;
    while (i < p.num_nodes && ++labels[i] == p.num_labels) labels[i++] = 0;
    if (i == p.num_nodes) break;
  }
  return best;
}

// The lowest energy reachable from `labels` by one expansion move, over all
// labels alpha and all subsets of nodes switching to alpha.
int64_t BestExpansionMove(const LabelingProblem& p, const std::vector<int>& labels) {
  int64_t best = LabelingEnergy(p, labels);
  for (int alpha = 0; alpha < p.num_labels; ++alpha) {
    for (int subset = 1; subset < (1 << p.num_nodes); ++subset) {
      std::vector<int> moved = labels;
      for (int n = 0; n < p.num_nodes; ++n) {
        if (subset & (1 << n)) moved[n] = alpha;
      }
      best = std::min(best, LabelingEnergy(p, moved));
    }
  }
  return best;
}

TEST(AlphaExpansionTest, TwoLabelsGiveTheExactMinimum) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const LabelingProblem p = RandomProblem(9, 2, 0.4, 0.1, &rng);
    std::vector<int> labels = CheapestLabels(p);
    AlphaExpansion(p, &labels);
    EXPECT_EQ(LabelingEnergy(p, labels), ExhaustiveMinimum(p)) << "trial " << trial;
  }
}

TEST(AlphaExpansionTest, CostsBeyondIntegerFlowsStillGiveTheExactMinimum) {
  // Costs scaled so that the flows could pass 2^31: the cuts then run in
  // doubles, and must find the same minima.
  std::mt19937 rng(5);
  for (int trial = 0; trial < 50; ++trial) {
    LabelingProblem p = RandomProblem(9, 2, 0.4, 0.1, &rng);
    for (int32_t& d : p.data) {
      if (d != kInfeasible) d *= 1 << 23;
    }
    for (int32_t& w : p.weights) w *= 1 << 23;
    std::vector<int> labels = CheapestLabels(p);
    AlphaExpansion(p, &labels);
    EXPECT_EQ(LabelingEnergy(p, labels), ExhaustiveMinimum(p)) << "trial " << trial;
  }
}

TEST(AlphaExpansionTest, ManyLabelsReachAnExpansionMinimumNearTheOptimum) {
  std::mt19937 rng(11);
  int optimal = 0;
  const int trials = 150;
  for (int trial = 0; trial < trials; ++trial) {
    const LabelingProblem p = RandomProblem(7, 4, 0.5, 0.2, &rng);
    std::vector<int> labels = CheapestLabels(p);
    AlphaExpansion(p, &labels, {/*max_cycles=*/10, /*min_relative_decrease=*/0});
    const int64_t energy = LabelingEnergy(p, labels);
    // No single expansion move lowers it (the algorithm's fixed point) ...
    EXPECT_EQ(energy, BestExpansionMove(p, labels)) << "trial " << trial;
    // ... which is within twice the optimum for Potts (Boykov et al. 2001).
    const int64_t minimum = ExhaustiveMinimum(p);
    EXPECT_LE(energy, 2 * minimum) << "trial " << trial;
    optimal += energy == minimum;
  }
  // Measured with this seed: the global optimum in 141 of 150 trials.
  EXPECT_GE(optimal, trials * 90 / 100);
}

TEST(AlphaExpansionTest, EnergyNeverIncreasesAndInfeasibleLabelsAreNeverUsed) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const LabelingProblem p = RandomProblem(400, 6, 0.02, 0.5, &rng);
    std::vector<int> labels = CheapestLabels(p);
    const AlphaExpansionSummary s = AlphaExpansion(p, &labels);
    ASSERT_FALSE(s.energies.empty());
    int64_t last = s.energies.front();
    for (int64_t e : s.move_energies) {
      EXPECT_LT(e, last);
      last = e;
    }
    for (size_t i = 1; i < s.energies.size(); ++i)
      EXPECT_LE(s.energies[i], s.energies[i - 1]);
    EXPECT_EQ(LabelingEnergy(p, labels), s.energies.back());
    for (int n = 0; n < p.num_nodes; ++n) EXPECT_NE(p.Data(n, labels[n]), kInfeasible);
  }
}

// A node left without any label (CheapestLabels where every label of a node
// is infeasible) makes the labelling infeasible; it was read as label -1,
// before the node's costs (AddressSanitizer: heap-buffer-overflow).
TEST(AlphaExpansionTest, ANodeWithoutALabelIsInfeasibleNotAnIndex) {
  LabelingProblem p;
  p.num_nodes = 2;
  p.num_labels = 2;
  p.data = {kInfeasible, kInfeasible, 3, 1};
  const std::vector<int> labels = CheapestLabels(p);
  EXPECT_EQ(labels, (std::vector<int>{-1, 1}));
  constexpr int64_t kInfinite = std::numeric_limits<int64_t>::max();
  EXPECT_EQ(LabelingEnergy(p, labels), kInfinite);
  EXPECT_EQ(LabelingEnergy(p, {0, 7}), kInfinite);
}

TEST(AlphaExpansionTest, SmoothnessMergesAChain) {
  // A chain whose ends prefer label 0 and middle slightly prefers 1: with a
  // strong Potts weight everything takes label 0.
  LabelingProblem p;
  p.num_nodes = 5;
  p.num_labels = 2;
  p.data = {0, 50, 0, 50, 10, 0, 0, 50, 0, 50};
  for (int i = 0; i + 1 < 5; ++i) {
    p.edges.push_back({i, i + 1});
    p.weights.push_back(20);
  }
  std::vector<int> labels = CheapestLabels(p);
  EXPECT_EQ(labels[2], 1);
  AlphaExpansion(p, &labels);
  EXPECT_EQ(labels, std::vector<int>(5, 0));
  EXPECT_EQ(LabelingEnergy(p, labels), 10);
}

// A w x h grid, 4-neighbours, Potts weight `weight`: label 0 feasible
// everywhere, each other label in a random rectangle (so that neighbours
// mostly share their feasible labels, as a mesh's triangles share cameras).
LabelingProblem GridProblem(int w, int h, int labels, int weight, std::mt19937* rng) {
  LabelingProblem p;
  p.num_nodes = w * h;
  p.num_labels = labels;
  std::uniform_int_distribution<int> cost(0, 100), x(0, w - 1), y(0, h - 1);
  std::vector<std::array<int, 4>> boxes(labels);
  for (auto& b : boxes) {
    const int x0 = x(*rng), x1 = x(*rng), y0 = y(*rng), y1 = y(*rng);
    b = {std::min(x0, x1), std::max(x0, x1), std::min(y0, y1), std::max(y0, y1)};
  }
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      for (int l = 0; l < labels; ++l) {
        const auto& b = boxes[l];
        const bool inside = i >= b[0] && i <= b[1] && j >= b[2] && j <= b[3];
        p.data.push_back(l == 0 || inside ? cost(*rng) : kInfeasible);
      }
      if (i + 1 < w) p.edges.push_back({j * w + i, j * w + i + 1});
      if (j + 1 < h) p.edges.push_back({j * w + i, (j + 1) * w + i});
    }
  }
  p.weights.assign(p.edges.size(), weight);
  return p;
}

bool SameFeasible(const LabelingProblem& p, int a, int b) {
  for (int l = 0; l < p.num_labels; ++l) {
    if ((p.Data(a, l) == kInfeasible) != (p.Data(b, l) == kInfeasible)) return false;
  }
  return true;
}

TEST(GroupNeighboursTest, GroupsAreConnectedAndShareFeasibleLabels) {
  std::mt19937 rng(13);
  const LabelingProblem p = GridProblem(30, 20, 5, 40, &rng);
  const GroupedProblem g = GroupNeighbours(p, 8);
  ASSERT_EQ(g.group_of.size(), static_cast<size_t>(p.num_nodes));
  g.problem.Check();
  std::vector<std::vector<int>> members(g.problem.num_nodes);
  for (int n = 0; n < p.num_nodes; ++n) {
    ASSERT_GE(g.group_of[n], 0);
    ASSERT_LT(g.group_of[n], g.problem.num_nodes);
    members[g.group_of[n]].push_back(n);
  }
  std::vector<std::vector<int>> adjacent(p.num_nodes);
  for (const auto& [a, b] : p.edges) {
    adjacent[a].push_back(b);
    adjacent[b].push_back(a);
  }
  for (const std::vector<int>& group : members) {
    ASSERT_FALSE(group.empty());
    EXPECT_LE(group.size(), 8u);
    for (int n : group) EXPECT_TRUE(SameFeasible(p, group.front(), n));
    // Connected through its own members.
    std::vector<int> reached = {group.front()};
    for (size_t i = 0; i < reached.size(); ++i) {
      for (int q : adjacent[reached[i]]) {
        if (g.group_of[q] == g.group_of[group.front()] &&
            std::find(reached.begin(), reached.end(), q) == reached.end())
          reached.push_back(q);
      }
    }
    EXPECT_EQ(reached.size(), group.size());
  }
  // Groups of several nodes, not singletons only: the grid's rectangles
  // leave most nodes a neighbour of the same feasible labels.
  EXPECT_LT(g.problem.num_nodes, p.num_nodes / 4);
}

TEST(GroupNeighboursTest, EveryGroupLabellingHasTheEnergyOfItsNodes) {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 10; ++trial) {
    const LabelingProblem p = GridProblem(25, 16, 6, 30, &rng);
    const GroupedProblem g = GroupNeighbours(p, 1 + trial);
    std::vector<int> group_labels(g.problem.num_nodes);
    for (int draw = 0; draw < 20; ++draw) {
      // A random feasible label for each group.
      for (int k = 0; k < g.problem.num_nodes; ++k) {
        std::vector<int> feasible;
        for (int l = 0; l < p.num_labels; ++l) {
          if (g.problem.Data(k, l) != kInfeasible) feasible.push_back(l);
        }
        ASSERT_FALSE(feasible.empty());
        group_labels[k] = feasible[rng() % feasible.size()];
      }
      std::vector<int> labels(p.num_nodes);
      for (int n = 0; n < p.num_nodes; ++n) labels[n] = group_labels[g.group_of[n]];
      EXPECT_EQ(LabelingEnergy(g.problem, group_labels), LabelingEnergy(p, labels))
          << "trial " << trial << " draw " << draw;
    }
  }
}

TEST(GroupNeighboursTest, CostsNearTheInfeasibleMarkKeepGroupsSmallEnoughToSum) {
  LabelingProblem p;
  p.num_nodes = 6;
  p.num_labels = 1;
  constexpr int32_t kCost = kInfeasible / 3 + 1;
  p.data.assign(6, kCost);
  for (int i = 0; i + 1 < 6; ++i) p.edges.push_back({i, i + 1});
  p.weights.assign(5, 1);
  const GroupedProblem g = GroupNeighbours(p, 16);
  // Two costs sum below kInfeasible, three would not.
  EXPECT_EQ(g.problem.num_nodes, 3);
  for (int32_t d : g.problem.data) EXPECT_EQ(d, 2 * kCost);
  EXPECT_EQ(LabelingEnergy(g.problem, {0, 0, 0}), LabelingEnergy(p, {0, 0, 0, 0, 0, 0}));
}

TEST(AlphaExpansionTest, GroupedMovesLabelWholeGroupsAndStayNearTheNodesEnergy) {
  std::mt19937 rng(19);
  double worst = 0;
  for (int trial = 0; trial < 10; ++trial) {
    // Smoothness strong against the data, as in texturing, where labels
    // form large regions.
    const LabelingProblem p = GridProblem(40, 30, 6, 20, &rng);
    std::vector<int> single = CheapestLabels(p);
    AlphaExpansion(p, &single);
    std::vector<int> grouped = CheapestLabels(p);
    const int64_t initial = LabelingEnergy(p, grouped);
    AlphaExpansionOptions options;
    options.group_size = 8;
    const AlphaExpansionSummary s = AlphaExpansion(p, &grouped, options);
    const int64_t energy = LabelingEnergy(p, grouped);
    EXPECT_EQ(s.energies.front(), initial);
    EXPECT_EQ(s.energies.back(), energy);
    EXPECT_LE(energy, initial);
    for (int n = 0; n < p.num_nodes; ++n) EXPECT_NE(p.Data(n, grouped[n]), kInfeasible);
    const GroupedProblem g = GroupNeighbours(p, 8);
    for (const auto& [a, b] : p.edges) {
      if (g.group_of[a] == g.group_of[b]) {
        EXPECT_EQ(grouped[a], grouped[b]);
      }
    }
    worst = std::max(worst, static_cast<double>(energy) / LabelingEnergy(p, single) - 1);
  }
  std::printf("grouped moves: energy at most %.2f%% above single nodes' moves\n",
              100 * worst);
  // Measured with this seed: at most 3.6% above.
  EXPECT_LT(worst, 0.05);
}

}  // namespace
}  // namespace studio4d::texture
