// Alpha-expansion over Boykov-Kolmogorov max-flow (see labeling.h).
#include "studio4d/texture/labeling.h"

#include <algorithm>
#include <limits>
#include <memory>

#include <maxflow/graph.h>

#include "studio4d/core/error.h"

namespace studio4d::texture {

namespace {
// libmaxflow ships these instantiations. Doubles hold integer sums exactly
// up to 2^53, far above any energy here; int32 when the flow cannot overflow.
using Graph = maxflow::Graph<double, double, double>;
using IntGraph = maxflow::Graph<int, int, int>;
constexpr int64_t kInfiniteEnergy = std::numeric_limits<int64_t>::max();

// One expansion move for `alpha` as a minimum cut over `members` (the nodes
// that may switch; node_of maps a node to its index there, -1 for fixed
// nodes). Fills *switched with the members the cut moves to alpha.
template <typename Cap>
void Cut(const LabelingProblem& problem, const std::vector<int>& labels,
         const std::vector<int>& offsets, const std::vector<int>& neighbours,
         const std::vector<int32_t>& neighbour_weights, const std::vector<int>& node_of,
         const std::vector<int>& members, int alpha, maxflow::Graph<Cap, Cap, Cap>* graph,
         std::vector<int64_t>* keep_cost_out, std::vector<int64_t>* switch_cost_out,
         std::vector<int>* switched) {
  std::vector<int64_t>& keep_cost = *keep_cost_out;
  std::vector<int64_t>& switch_cost = *switch_cost_out;
  graph->reset();
  graph->add_node(static_cast<int>(members.size()));
  keep_cost.assign(members.size(), 0);
  switch_cost.assign(members.size(), 0);
  for (size_t i = 0; i < members.size(); ++i) {
    const int p = members[i];
    keep_cost[i] += problem.Data(p, labels[p]);
    switch_cost[i] += problem.Data(p, alpha);
    for (int k = offsets[p]; k < offsets[p + 1]; ++k) {
      const int q = neighbours[k];
      const int64_t w = neighbour_weights[k];
      if (w == 0) continue;
      const int j = node_of[q];
      if (j < 0) {
        // q is fixed (at alpha or at a label alpha cannot take over).
        keep_cost[i] += w * (labels[p] != labels[q]);
        switch_cost[i] += w * (alpha != labels[q]);
      } else if (p < q) {
        // Both may switch: E(0,0) = w[f_p != f_q], E(0,1) = E(1,0) = w,
        // E(1,1) = 0 (labels[p], labels[q] != alpha). Decomposed as
        // (w - A) on x_p = 1, w on x_q = 0, and 2w - A on the cut where
        // p keeps and q switches (x_p = 0, x_q = 1).
        const int64_t a = w * (labels[p] != labels[q]);
        switch_cost[i] += w - a;
        keep_cost[j] += w;
        graph->add_edge(static_cast<int>(i), j, static_cast<Cap>(2 * w - a), Cap(0));
      }
    }
  }
  for (size_t i = 0; i < members.size(); ++i) {
    // A node in the sink segment switches and pays cap_source.
    const int64_t low = std::min(keep_cost[i], switch_cost[i]);
    graph->add_tweights(static_cast<int>(i), static_cast<Cap>(switch_cost[i] - low),
                        static_cast<Cap>(keep_cost[i] - low));
  }
  graph->maxflow();
  switched->clear();
  for (size_t i = 0; i < members.size(); ++i) {
    if (graph->what_segment(static_cast<int>(i)) == maxflow::Graph<Cap, Cap, Cap>::SINK)
      switched->push_back(members[i]);
  }
}

}  // namespace

void LabelingProblem::Check() const {
  S4D_CHECK(num_nodes >= 0 && num_labels >= 1, "LabelingProblem: {} nodes, {} labels",
            num_nodes, num_labels);
  S4D_CHECK(data.size() == static_cast<size_t>(num_nodes) * num_labels,
            "LabelingProblem::data has {} entries, expected {}", data.size(),
            static_cast<size_t>(num_nodes) * num_labels);
  S4D_CHECK(weights.size() == edges.size(),
            "LabelingProblem::weights has {} entries for {} edges", weights.size(),
            edges.size());
  for (size_t e = 0; e < edges.size(); ++e) {
    const auto& [p, q] = edges[e];
    S4D_CHECK(p >= 0 && q >= 0 && p < num_nodes && q < num_nodes && p != q,
              "LabelingProblem::edges[{}] = ({}, {}) is not a pair of distinct nodes", e,
              p, q);
    S4D_CHECK(weights[e] >= 0, "LabelingProblem::weights[{}] is negative", e);
  }
  for (int32_t d : data) S4D_CHECK(d >= 0, "LabelingProblem::data has a negative cost");
}

void AlphaExpansionOptions::Check() const {
  S4D_CHECK(max_cycles >= 0, "AlphaExpansionOptions::max_cycles must be >= 0");
  S4D_CHECK(min_relative_decrease >= 0,
            "AlphaExpansionOptions::min_relative_decrease must be >= 0");
}

int64_t LabelingEnergy(const LabelingProblem& problem, const std::vector<int>& labels) {
  S4D_CHECK(labels.size() == static_cast<size_t>(problem.num_nodes),
            "LabelingEnergy: {} labels for {} nodes", labels.size(), problem.num_nodes);
  int64_t energy = 0;
  for (int p = 0; p < problem.num_nodes; ++p) {
    // No label at all (CheapestLabels' -1 for a node where every label is
    // infeasible) is infeasible too, not an index.
    if (labels[p] < 0 || labels[p] >= problem.num_labels) return kInfiniteEnergy;
    const int32_t d = problem.Data(p, labels[p]);
    if (d == kInfeasible) return kInfiniteEnergy;
    energy += d;
  }
  for (size_t e = 0; e < problem.edges.size(); ++e) {
    const auto& [p, q] = problem.edges[e];
    if (labels[p] != labels[q]) energy += problem.weights[e];
  }
  return energy;
}

std::vector<int> CheapestLabels(const LabelingProblem& problem) {
  std::vector<int> labels(problem.num_nodes, -1);
  for (int p = 0; p < problem.num_nodes; ++p) {
    int32_t best = kInfeasible;
    for (int l = 0; l < problem.num_labels; ++l) {
      const int32_t d = problem.Data(p, l);
      if (d < best) {
        best = d;
        labels[p] = l;
      }
    }
  }
  return labels;
}

AlphaExpansionSummary AlphaExpansion(const LabelingProblem& problem,
                                     std::vector<int>* labels_in_out,
                                     const AlphaExpansionOptions& options) {
  problem.Check();
  options.Check();
  std::vector<int>& labels = *labels_in_out;
  AlphaExpansionSummary summary;
  int64_t energy = LabelingEnergy(problem, labels);
  S4D_CHECK(energy != kInfiniteEnergy,
            "AlphaExpansion: the initial labelling uses an infeasible label");
  summary.energies.push_back(energy);

  const int n = problem.num_nodes;
  // Neighbours of each node (CSR) with the weight of the shared edge.
  std::vector<int> offsets(n + 1, 0);
  for (const auto& [p, q] : problem.edges) {
    ++offsets[p + 1];
    ++offsets[q + 1];
  }
  for (int p = 0; p < n; ++p) offsets[p + 1] += offsets[p];
  std::vector<int> neighbours(offsets[n]);
  std::vector<int32_t> neighbour_weights(offsets[n]);
  {
    std::vector<int> fill(offsets.begin(), offsets.end() - 1);
    for (size_t e = 0; e < problem.edges.size(); ++e) {
      const auto& [p, q] = problem.edges[e];
      neighbours[fill[p]] = q;
      neighbour_weights[fill[p]++] = problem.weights[e];
      neighbours[fill[q]] = p;
      neighbour_weights[fill[q]++] = problem.weights[e];
    }
  }

  // The nodes that can take each label (CSR by label): a move visits only
  // these, not every node (a camera sees a fraction of the mesh).
  const int num_labels = problem.num_labels;
  std::vector<int> feasible_offsets(num_labels + 1, 0), feasible;
  for (int p = 0; p < n; ++p) {
    for (int l = 0; l < num_labels; ++l)
      feasible_offsets[l + 1] += problem.Data(p, l) != kInfeasible;
  }
  for (int l = 0; l < num_labels; ++l) feasible_offsets[l + 1] += feasible_offsets[l];
  feasible.resize(feasible_offsets[num_labels]);
  {
    std::vector<int> fill(feasible_offsets.begin(), feasible_offsets.end() - 1);
    for (int p = 0; p < n; ++p) {
      for (int l = 0; l < num_labels; ++l) {
        if (problem.Data(p, l) != kInfeasible) feasible[fill[l]++] = p;
      }
    }
  }

  std::vector<int> node_of(n, -1);  // graph node of p in the current move, or -1
  std::vector<int> members;
  std::vector<int64_t> keep_cost, switch_cost;
  std::vector<int> switched;
  std::vector<uint8_t> is_switched(n, 0);
  // Max-flow in 32-bit integers when no move's flow can reach 2^31 (the sum
  // of every node's largest feasible data cost and twice every edge weight
  // bounds it): half the memory of doubles, and faster. Doubles beyond.
  int64_t flow_bound = 0;
  for (int p = 0; p < n; ++p) {
    int32_t largest = 0;
    for (int l = 0; l < num_labels; ++l) {
      const int32_t d = problem.Data(p, l);
      if (d != kInfeasible) largest = std::max(largest, d);
    }
    flow_bound += largest;
  }
  for (int32_t w : problem.weights) flow_bound += 2 * static_cast<int64_t>(w);
  std::unique_ptr<IntGraph> int_graph;
  std::unique_ptr<Graph> double_graph;
  const int max_nodes = std::max(n, 1);
  const int max_edges = std::max<int>(problem.edges.size(), 1);
  if (flow_bound < std::numeric_limits<int32_t>::max()) {
    int_graph = std::make_unique<IntGraph>(max_nodes, max_edges);
  } else {
    double_graph = std::make_unique<Graph>(max_nodes, max_edges);
  }

  for (int cycle = 0; cycle < options.max_cycles; ++cycle) {
    const int64_t cycle_start = energy;
    for (int alpha = 0; alpha < num_labels; ++alpha) {
      // Nodes that may switch to alpha; the others keep their label.
      for (int p : members) node_of[p] = -1;
      members.clear();
      for (int k = feasible_offsets[alpha]; k < feasible_offsets[alpha + 1]; ++k) {
        const int p = feasible[k];
        if (labels[p] != alpha) {
          node_of[p] = static_cast<int>(members.size());
          members.push_back(p);
        }
      }
      if (members.empty()) continue;
      ++summary.expansions;
      if (int_graph) {
        Cut(problem, labels, offsets, neighbours, neighbour_weights, node_of, members,
            alpha, int_graph.get(), &keep_cost, &switch_cost, &switched);
      } else {
        Cut(problem, labels, offsets, neighbours, neighbour_weights, node_of, members,
            alpha, double_graph.get(), &keep_cost, &switch_cost, &switched);
      }
      if (switched.empty()) continue;
      int64_t delta = 0;
      for (int p : switched) is_switched[p] = 1;
      for (int p : switched) {
        delta +=
            static_cast<int64_t>(problem.Data(p, alpha)) - problem.Data(p, labels[p]);
        for (int k = offsets[p]; k < offsets[p + 1]; ++k) {
          const int q = neighbours[k];
          const int64_t w = neighbour_weights[k];
          if (is_switched[q]) {
            if (p < q) delta -= w * (labels[p] != labels[q]);  // both now alpha
          } else {
            delta += w * ((alpha != labels[q]) - (labels[p] != labels[q]));
          }
        }
      }
      if (delta < 0) {
        for (int p : switched) labels[p] = alpha;
        energy += delta;
        summary.move_energies.push_back(energy);
      }
      for (int p : switched) is_switched[p] = 0;
    }
    summary.energies.push_back(energy);
    ++summary.cycles;
    if (cycle_start - energy <=
        options.min_relative_decrease *
            static_cast<double>(std::max<int64_t>(cycle_start, 1)))
      break;
  }
  return summary;
}

}  // namespace studio4d::texture
