// Alpha-expansion over Boykov-Kolmogorov max-flow (see labeling.h).
#include "studio4d/texture/labeling.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <utility>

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
  S4D_CHECK(group_size >= 1, "AlphaExpansionOptions::group_size must be >= 1");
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

namespace {

// Neighbours of each node (CSR) with the weight of the shared edge.
struct Neighbourhood {
  std::vector<int> offsets, neighbours;
  std::vector<int32_t> weights;
};

Neighbourhood NeighbourhoodOf(const LabelingProblem& problem) {
  const int n = problem.num_nodes;
  Neighbourhood r;
  r.offsets.assign(n + 1, 0);
  for (const auto& [p, q] : problem.edges) {
    ++r.offsets[p + 1];
    ++r.offsets[q + 1];
  }
  for (int p = 0; p < n; ++p) r.offsets[p + 1] += r.offsets[p];
  r.neighbours.resize(r.offsets[n]);
  r.weights.resize(r.offsets[n]);
  std::vector<int> fill(r.offsets.begin(), r.offsets.end() - 1);
  for (size_t e = 0; e < problem.edges.size(); ++e) {
    const auto& [p, q] = problem.edges[e];
    r.neighbours[fill[p]] = q;
    r.weights[fill[p]++] = problem.weights[e];
    r.neighbours[fill[q]] = p;
    r.weights[fill[q]++] = problem.weights[e];
  }
  return r;
}

// The expansion cycles from `labels`, whose energy is `energy`: the moves of
// AlphaExpansion on the problem as given.
void Expand(const LabelingProblem& problem, const AlphaExpansionOptions& options,
            int64_t energy, std::vector<int>* labels_in_out,
            AlphaExpansionSummary* summary_out) {
  std::vector<int>& labels = *labels_in_out;
  AlphaExpansionSummary& summary = *summary_out;
  const int n = problem.num_nodes;
  const Neighbourhood csr = NeighbourhoodOf(problem);
  const std::vector<int>& offsets = csr.offsets;
  const std::vector<int>& neighbours = csr.neighbours;
  const std::vector<int32_t>& neighbour_weights = csr.weights;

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
}

}  // namespace

GroupedProblem GroupNeighbours(const LabelingProblem& problem, int max_group_size) {
  S4D_CHECK(max_group_size >= 1, "GroupNeighbours: max_group_size must be >= 1");
  const int n = problem.num_nodes, num_labels = problem.num_labels;
  GroupedProblem grouped;
  grouped.group_of.assign(n, -1);

  const Neighbourhood csr = NeighbourhoodOf(problem);
  const std::vector<int>& offsets = csr.offsets;
  const std::vector<int>& neighbours = csr.neighbours;
  const std::vector<int32_t>& neighbour_weights = csr.weights;
  const auto row = [&](int p) {
    return &problem.data[static_cast<size_t>(p) * num_labels];
  };
  // Which labels are feasible, folded into 64 bits (compared in full when
  // the folds agree), and the largest feasible cost.
  std::vector<uint64_t> feasible_bits(n);
  int32_t largest = 0;
  for (int p = 0; p < n; ++p) {
    const int32_t* d = row(p);
    uint64_t bits = 0;
    int32_t most = 0;
    for (int l = 0; l < num_labels; ++l) {
      const bool feasible = d[l] != kInfeasible;
      bits |= uint64_t{feasible} << (l & 63);
      most = std::max(most, feasible ? d[l] : 0);
    }
    feasible_bits[p] = bits;
    largest = std::max(largest, most);
  }
  const auto same_feasible = [&](int p, int q) {
    if (feasible_bits[p] != feasible_bits[q]) return false;
    if (num_labels <= 64) return true;
    const int32_t *a = row(p), *b = row(q);
    for (int l = 0; l < num_labels; ++l) {
      if ((a[l] == kInfeasible) != (b[l] == kInfeasible)) return false;
    }
    return true;
  };
  // A group's summed costs must stay below kInfeasible.
  const int group_size = static_cast<int>(
      std::min<int64_t>(max_group_size, largest > 0 ? (kInfeasible - 1) / largest : n));

  // Groups grown breadth first from each node not yet in one, in node
  // order; `members` holds them one after another, `starts` where each
  // begins.
  std::vector<int> members, starts;
  members.reserve(n);
  for (int seed = 0; seed < n; ++seed) {
    if (grouped.group_of[seed] >= 0) continue;
    const int g = static_cast<int>(starts.size());
    const size_t start = members.size();
    starts.push_back(static_cast<int>(start));
    grouped.group_of[seed] = g;
    members.push_back(seed);
    for (size_t next = start; next < members.size(); ++next) {
      const int u = members[next];
      for (int k = offsets[u]; k < offsets[u + 1]; ++k) {
        if (members.size() - start >= static_cast<size_t>(group_size)) break;
        const int q = neighbours[k];
        if (grouped.group_of[q] >= 0 || !same_feasible(seed, q)) continue;
        grouped.group_of[q] = g;
        members.push_back(q);
      }
    }
  }
  const int groups = static_cast<int>(starts.size());
  starts.push_back(n);

  LabelingProblem& coarse = grouped.problem;
  coarse.num_nodes = groups;
  coarse.num_labels = num_labels;
  coarse.data.assign(static_cast<size_t>(groups) * num_labels, 0);
  coarse.edges.reserve(problem.edges.size() / 2);
  coarse.weights.reserve(problem.edges.size() / 2);
  // Edges to groups of higher index, merged per pair of groups (a group has
  // a dozen neighbours at most: a linear search finds repeats).
  std::vector<std::pair<int, int32_t>> around;
  for (int g = 0; g < groups; ++g) {
    int32_t* d = &coarse.data[static_cast<size_t>(g) * num_labels];
    around.clear();
    for (int i = starts[g]; i < starts[g + 1]; ++i) {
      const int p = members[i];
      const int32_t* dp = row(p);
      for (int l = 0; l < num_labels; ++l)
        d[l] = dp[l] == kInfeasible ? kInfeasible : d[l] + dp[l];
      for (int k = offsets[p]; k < offsets[p + 1]; ++k) {
        const int h = grouped.group_of[neighbours[k]];
        if (h <= g) continue;
        auto it = std::find_if(around.begin(), around.end(),
                               [h](const auto& e) { return e.first == h; });
        if (it == around.end()) {
          around.emplace_back(h, neighbour_weights[k]);
        } else {
          it->second += neighbour_weights[k];
        }
      }
    }
    for (const auto& [h, w] : around) {
      coarse.edges.push_back({g, h});
      coarse.weights.push_back(w);
    }
  }
  return grouped;
}

AlphaExpansionSummary AlphaExpansion(const LabelingProblem& problem,
                                     std::vector<int>* labels_in_out,
                                     const AlphaExpansionOptions& options) {
  problem.Check();
  options.Check();
  std::vector<int>& labels = *labels_in_out;
  AlphaExpansionSummary summary;
  const int64_t energy = LabelingEnergy(problem, labels);
  S4D_CHECK(energy != kInfiniteEnergy,
            "AlphaExpansion: the initial labelling uses an infeasible label");
  summary.energies.push_back(energy);
  if (options.group_size == 1) {
    Expand(problem, options, energy, &labels, &summary);
    return summary;
  }

  const GroupedProblem grouped = GroupNeighbours(problem, options.group_size);
  const LabelingProblem& coarse = grouped.problem;
  const std::vector<int>& group_of = grouped.group_of;
  // Each group starts at the member's label that costs the group least
  // (the members' feasible labels are the same).
  std::vector<int> group_labels(coarse.num_nodes, -1);
  for (int p = 0; p < problem.num_nodes; ++p) {
    int& label = group_labels[group_of[p]];
    if (label < 0 ||
        coarse.Data(group_of[p], labels[p]) < coarse.Data(group_of[p], label))
      label = labels[p];
  }
  // The moves on the groups, from their own starting energy.
  AlphaExpansionSummary on_groups;
  on_groups.energies.push_back(LabelingEnergy(coarse, group_labels));
  Expand(coarse, options, on_groups.energies.back(), &group_labels, &on_groups);
  summary.expansions = on_groups.expansions;
  summary.cycles = on_groups.cycles;
  summary.move_energies = std::move(on_groups.move_energies);
  if (on_groups.energies.back() < energy) {
    for (int p = 0; p < problem.num_nodes; ++p) labels[p] = group_labels[group_of[p]];
    summary.energies.insert(summary.energies.end(), on_groups.energies.begin() + 1,
                            on_groups.energies.end());
  } else {
    summary.energies.push_back(energy);
  }
  return summary;
}

}  // namespace studio4d::texture
