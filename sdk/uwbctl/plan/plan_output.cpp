#include "sdk/uwbctl/plan/plan_output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace uwb {
namespace {

constexpr double kPxPerM = 20.0;
constexpr double kMargin = 50.0;   // px around the floor (room for the anchor labels)
constexpr double kLegend = 60.0;   // px below the floor

std::string Num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", v);
  return b;
}

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

const char* CellColour(const PointCoverage& p, const CoverageGoal& g) {
  if (p.meets_goal) return "#4caf50";
  if (p.los_anchors >= g.min_anchors) return "#ffeb3b";
  if (p.los_anchors == g.min_anchors - 1) return "#ff9800";
  return "#e53935";
}

}  // namespace

double CoveragePercent(const CoverageReport& c) {
  if (c.points.empty()) return 100.0;
  return std::floor(1000.0 * static_cast<double>(c.meeting_goal) / static_cast<double>(c.points.size())) / 10.0;
}

std::string AnchorId(uint32_t id) {
  char b[16];
  std::snprintf(b, sizeof b, "0x%02x", id);
  return b;
}

std::string RenderSurveyCsv(const std::vector<Eigen::Vector3d>& anchors, const std::vector<std::string>& ids) {
  std::string out = "id,x,y,z\n";
  for (size_t i = 0; i < anchors.size(); ++i) {
    char line[160];
    std::snprintf(line, sizeof line, "%s,%.4f,%.4f,%.4f\n", ids.at(i).c_str(), anchors[i].x(), anchors[i].y(),
                  anchors[i].z());
    out += line;
  }
  return out;
}

std::string RenderCoverageSvg(const CoverageMap& m) {
  const SiteBounds& floor = *m.floor;
  Eigen::Vector2d lo(std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (size_t i = 0; i < floor.vertex_count; ++i) {
    lo = lo.cwiseMin(floor.vertices[i].cast<double>());
    hi = hi.cwiseMax(floor.vertices[i].cast<double>());
  }
  if (floor.vertex_count == 0) lo = hi = Eigen::Vector2d::Zero();
  const double w = (hi.x() - lo.x()) * kPxPerM + 2 * kMargin;
  const double h = (hi.y() - lo.y()) * kPxPerM + 2 * kMargin + kLegend;
  const auto X = [&](double x) { return Num(kMargin + (x - lo.x()) * kPxPerM); };
  const auto Y = [&](double y) { return Num(kMargin + (hi.y() - y) * kPxPerM); };
  std::string s;
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + Num(w) + "\" height=\"" + Num(h) +
       "\" viewBox=\"0 0 " + Num(w) + " " + Num(h) + "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  s += "<title>" + Escape(m.title) + "</title>\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  // Floor outline.
  std::string pts;
  for (size_t i = 0; i < floor.vertex_count; ++i)
    pts += X(floor.vertices[i].x()) + "," + Y(floor.vertices[i].y()) + " ";
  s += "<polygon class=\"floor\" points=\"" + pts + "\" fill=\"#f5f5f5\" stroke=\"#333\" stroke-width=\"2\"/>\n";
  // Cells.
  const double half = m.grid_m / 2, cell = m.grid_m * kPxPerM;
  s += "<g class=\"cells\" fill-opacity=\"0.75\">\n";
  for (const PointCoverage& p : m.coverage->points) {
    s += "<rect x=\"" + X(p.position.x() - half) + "\" y=\"" + Y(p.position.y() + half) + "\" width=\"" + Num(cell) +
         "\" height=\"" + Num(cell) + "\" fill=\"" + CellColour(p, m.goal) + "\"><title>" + Num(p.position.x()) +
         ", " + Num(p.position.y()) + ": " + std::to_string(p.los_anchors) + " LOS, HDOP " +
         (std::isfinite(p.hdop) ? Num(p.hdop) : std::string("inf")) + "</title></rect>\n";
  }
  s += "</g>\n";
  // Obstacles and walls.
  for (const RfObstacle& o : m.rf->obstacles()) {
    std::string op;
    for (const Eigen::Vector2d& v : o.footprint) op += X(v.x()) + "," + Y(v.y()) + " ";
    s += "<polygon class=\"obstacle\" points=\"" + op + "\" fill=\"#757575\" fill-opacity=\"0.8\" stroke=\"#424242\"/>\n";
  }
  for (const RfWall& wl : m.rf->walls())
    s += "<line class=\"wall\" x1=\"" + X(wl.a.x()) + "\" y1=\"" + Y(wl.a.y()) + "\" x2=\"" + X(wl.b.x()) + "\" y2=\"" +
         Y(wl.b.y()) + "\" stroke=\"black\" stroke-width=\"3\"/>\n";
  // Anchors.
  for (size_t i = 0; i < m.anchors->size(); ++i) {
    const Eigen::Vector3d& a = (*m.anchors)[i];
    s += "<circle class=\"anchor\" cx=\"" + X(a.x()) + "\" cy=\"" + Y(a.y()) +
         "\" r=\"5\" fill=\"#1565c0\" stroke=\"white\"/><text x=\"" + Num(kMargin + (a.x() - lo.x()) * kPxPerM + 6) +
         "\" y=\"" + Num(kMargin + (hi.y() - a.y()) * kPxPerM - 6) + "\" fill=\"#0d47a1\">" +
         Escape(m.ids->at(i)) + "</text>\n";
  }
  // Legend.
  const double ly = h - kLegend + 18;
  char goal[200];
  std::snprintf(goal, sizeof goal, "goal: >= %d LOS anchors, HDOP <= %.2f; %zu of %zu points (%.1f %%) meet it",
                m.goal.min_anchors, m.goal.max_hdop, m.coverage->meeting_goal, m.coverage->points.size(),
                CoveragePercent(*m.coverage));
  s += "<text x=\"" + Num(kMargin) + "\" y=\"" + Num(ly) + "\">" + Escape(goal) + "</text>\n";
  const struct {
    const char* colour;
    const char* label;
  } keys[] = {{"#4caf50", "meets goal"}, {"#ffeb3b", "HDOP too high"}, {"#ff9800", "1 anchor short"},
              {"#e53935", "2+ short"}};
  double lx = kMargin;
  for (const auto& k : keys) {
    s += "<rect x=\"" + Num(lx) + "\" y=\"" + Num(ly + 10) + "\" width=\"12\" height=\"12\" fill=\"" + k.colour +
         "\"/><text x=\"" + Num(lx + 16) + "\" y=\"" + Num(ly + 20) + "\">" + k.label + "</text>\n";
    lx += 120;
  }
  s += "</svg>\n";
  return s;
}

}  // namespace uwb
