// The graph of pairs that heard each other: connected components and odd cycles, for the solvers'
// observability checks. Vertices are 0..n-1, edges index pairs. Thread-safety: pure functions.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "daemon/calibration/calibration_types.h"

namespace uwb::calibration {

// Component label per vertex (0, 1, ...; in order of the lowest vertex), vertices without edges
// included as their own component.
std::vector<int> Components(int n, const std::vector<std::pair<int, int>>& edges);

// True when the graph (restricted to vertices with edges) has no odd cycle.
bool IsBipartite(int n, const std::vector<std::pair<int, int>>& edges);

// "{board 0x.., board 0x..} and {board 0x..}" for the components of `labels` (ids[i] per vertex),
// each component listed with at most 8 names.
std::string DescribeComponents(const std::vector<int>& labels, const std::vector<BoardId>& ids);

}  // namespace uwb::calibration
