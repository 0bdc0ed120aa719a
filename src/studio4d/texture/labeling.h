// Multi-label energy minimisation by alpha-expansion graph cuts (Boykov,
// Veksler and Zabih, "Fast approximate energy minimization via graph cuts",
// PAMI 2001), each expansion move solved exactly as a binary s-t min cut
// (Kolmogorov and Zabih, "What energy functions can be minimized via graph
// cuts?", PAMI 2004) with Boykov and Kolmogorov's max-flow (libmaxflow).
//
// The energy is E(f) = sum_p D_p(f_p) + sum_(p,q) w_pq [f_p != f_q] (Potts),
// integer costs, so energies are exact and comparable. A label may be
// infeasible for a node (kInfeasible): expansions never move a node onto it.
// The texturer uses it with triangles as nodes and cameras as labels, and
// lets the moves label groups of neighbouring triangles (GroupNeighbours),
// as graph cuts over superpixels do for images: the cuts run through a
// fraction of the nodes where the labels form large regions anyway.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace studio4d::texture {

inline constexpr int32_t kInfeasible = std::numeric_limits<int32_t>::max();

struct LabelingProblem {
  int num_nodes = 0;
  int num_labels = 0;
  // Data costs, node-major: data[p * num_labels + l] >= 0, or kInfeasible.
  std::vector<int32_t> data;
  // Undirected neighbour pairs and their Potts weights (>= 0).
  std::vector<std::array<int, 2>> edges;
  std::vector<int32_t> weights;

  int32_t Data(int node, int label) const {
    return data[static_cast<size_t>(node) * num_labels + label];
  }
  // Throws studio4d::Error naming the inconsistent field.
  void Check() const;
};

struct AlphaExpansionOptions {
  // Passes over all labels; stops earlier when a whole pass lowers the
  // energy by less than `min_relative_decrease`. Default 1: on the studio
  // preset's 5 mm hull (248k triangles) the second pass lowers the energy
  // by another 0.46% for 30% more labelling time, and leaves the
  // leave-one-out PSNR where it was (29.605 against 29.602 dB over 16 held-out
  // views).
  int max_cycles = 1;
  // Default 1e-3: the last passes of a labelling that has settled move a
  // few triangles for no visible change.
  double min_relative_decrease = 1e-3;
  // The most nodes solved as one (default 1: the moves work on the nodes
  // themselves). Above 1, neighbouring nodes with the same feasible labels
  // are grouped first (GroupNeighbours), up to this many, and the moves
  // label whole groups: a move's cut then runs through a fraction of the
  // nodes. The energy stays the problem's own, over the labellings constant
  // on each group; the result is kept only if it is lower than the initial
  // labelling's.
  int group_size = 1;
  void Check() const;
};

struct AlphaExpansionSummary {
  // The energy of the initial labelling, then after each cycle.
  std::vector<int64_t> energies;
  // The energy after every accepted expansion move, in order (for tests:
  // it never increases).
  std::vector<int64_t> move_energies;
  int expansions = 0;  // moves tried
  int cycles = 0;
};

// Energy of a labelling; kInfeasible data terms make it
// std::numeric_limits<int64_t>::max().
int64_t LabelingEnergy(const LabelingProblem& problem, const std::vector<int>& labels);

// Minimises the energy from `labels` (which must be feasible for every node),
// in place. Each move is kept only if it lowers the energy.
AlphaExpansionSummary AlphaExpansion(const LabelingProblem& problem,
                                     std::vector<int>* labels,
                                     const AlphaExpansionOptions& options = {});

// A problem over groups of a finer one's nodes, each group taking one label.
struct GroupedProblem {
  LabelingProblem problem;    // nodes: the groups
  std::vector<int> group_of;  // the finer problem's node -> its group
};

// Groups connected nodes of the same feasible labels, up to
// `max_group_size` a group: each node not yet in a group, in node order,
// starts one, which grows breadth first over the neighbours that share the
// starting node's feasible labels. A group's data cost is its members' sum,
// and the weight between two groups the sum over the edges between them;
// edges within a group fall away (its members always agree). So for every
// labelling of the groups, LabelingEnergy of the grouped problem equals
// that of the finer problem labelled through group_of. Groups are kept
// small enough that their summed costs stay below kInfeasible.
GroupedProblem GroupNeighbours(const LabelingProblem& problem, int max_group_size);

// Each node's cheapest feasible label (ties: the lowest label); -1 for a
// node with none.
std::vector<int> CheapestLabels(const LabelingProblem& problem);

}  // namespace studio4d::texture
