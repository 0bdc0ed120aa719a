// Alpha-expansion against exhaustive search on tiny random problems.
#include "studio4d/texture/labeling.h"

#include <limits>
#include <random>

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

}  // namespace
}  // namespace studio4d::texture
