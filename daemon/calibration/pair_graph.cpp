#include "daemon/calibration/pair_graph.h"

#include <algorithm>
#include <deque>

namespace uwb::calibration {
namespace {

std::vector<std::vector<int>> Adjacency(int n, const std::vector<std::pair<int, int>>& edges) {
  std::vector<std::vector<int>> adj(static_cast<size_t>(n));
  for (const auto& [a, b] : edges) {
    adj[size_t(a)].push_back(b);
    adj[size_t(b)].push_back(a);
  }
  return adj;
}

}  // namespace

std::vector<int> Components(int n, const std::vector<std::pair<int, int>>& edges) {
  const auto adj = Adjacency(n, edges);
  std::vector<int> label(size_t(n), -1);
  int next = 0;
  for (int s = 0; s < n; ++s) {
    if (label[size_t(s)] >= 0) continue;
    std::deque<int> q{s};
    label[size_t(s)] = next;
    while (!q.empty()) {
      const int v = q.front();
      q.pop_front();
      for (int w : adj[size_t(v)]) {
        if (label[size_t(w)] < 0) {
          label[size_t(w)] = next;
          q.push_back(w);
        }
      }
    }
    ++next;
  }
  return label;
}

bool IsBipartite(int n, const std::vector<std::pair<int, int>>& edges) {
  const auto adj = Adjacency(n, edges);
  std::vector<int> side(size_t(n), -1);
  for (int s = 0; s < n; ++s) {
    if (side[size_t(s)] >= 0) continue;
    side[size_t(s)] = 0;
    std::deque<int> q{s};
    while (!q.empty()) {
      const int v = q.front();
      q.pop_front();
      for (int w : adj[size_t(v)]) {
        if (side[size_t(w)] < 0) {
          side[size_t(w)] = 1 - side[size_t(v)];
          q.push_back(w);
        } else if (side[size_t(w)] == side[size_t(v)]) {
          return false;
        }
      }
    }
  }
  return true;
}

std::string DescribeComponents(const std::vector<int>& labels, const std::vector<BoardId>& ids) {
  const int count = labels.empty() ? 0 : *std::max_element(labels.begin(), labels.end()) + 1;
  std::string out;
  for (int c = 0; c < count; ++c) {
    if (!out.empty()) out += " and ";
    out += "{";
    int listed = 0, total = 0;
    for (size_t i = 0; i < labels.size(); ++i) {
      if (labels[i] != c) continue;
      ++total;
      if (listed < 8) {
        if (listed > 0) out += ", ";
        out += BoardName(ids[i]);
        ++listed;
      }
    }
    if (total > listed) out += ", +" + std::to_string(total - listed) + " more";
    out += "}";
  }
  return out;
}

}  // namespace uwb::calibration
