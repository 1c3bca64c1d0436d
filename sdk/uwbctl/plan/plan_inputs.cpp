#include "sdk/uwbctl/plan/plan_inputs.h"

#include <limits>
#include <string>

namespace uwb {

Result<PlanInputs> PlanInputsFromScenario(const sim::Scenario& s) {
  const std::string where = s.file.empty() ? std::string("scenario") : s.file;
  PlanInputs in;
  if (!s.floor.empty()) {
    if (s.floor.size() > kMaxBoundsVertices)
      return Status(StatusCode::kInvalidArgument, where + ": site.floor: more than 16 points");
    for (const Eigen::Vector2d& v : s.floor) in.floor.vertices[in.floor.vertex_count++] = v.cast<Scalar>();
  } else {
    if (!(s.size_m.x() > 0 && s.size_m.y() > 0))
      return Status(StatusCode::kInvalidArgument, where + ": site.size_m: x and y must be > 0 to plan");
    in.floor = SiteBounds::Box(0, 0, static_cast<Scalar>(s.size_m.x()), static_cast<Scalar>(s.size_m.y()));
  }
  if (const Status st = in.floor.Validate(); !st.ok())
    return Status(StatusCode::kInvalidArgument, where + ": site floor: " + std::string(st.message()));

  RfModel m;
  m.tx_power_dbm = s.channel.tx_power_dbm;
  m.path_loss_1m_db = s.channel.path_loss_1m_db + (s.phy.channel == 9 ? 1.8 : 0.0);  // as propagation.cpp
  m.path_loss_exponent = s.channel.path_loss_exponent;
  m.sensitivity_dbm = s.channel.sensitivity_dbm;
  m.interference_floor_dbm = s.channel.interference_floor_dbm;
  m.capture = s.channel.capture;
  m.capture_margin_db = s.channel.capture_margin_db;
  m.planning_margin_db = s.plan.planning_margin_db;
  std::vector<RfWall> walls;
  for (const sim::Wall& w : s.walls) walls.push_back(RfWall{w.a, w.b, w.height_m, w.rf.attenuation_db});
  std::vector<RfObstacle> obstacles;
  for (const sim::Box& b : s.obstacles) {
    RfObstacle o;
    o.footprint = {{b.min.x(), b.min.y()}, {b.max.x(), b.min.y()}, {b.max.x(), b.max.y()}, {b.min.x(), b.max.y()}};
    o.z_min_m = b.min.z();
    o.z_max_m = b.max.z();
    o.attenuation_db = b.rf.attenuation_db;
    obstacles.push_back(std::move(o));
  }
  in.rf = SiteRf(m, std::move(walls), std::move(obstacles));
  if (const Status st = in.rf.Validate(); !st.ok())
    return Status(StatusCode::kInvalidArgument, where + ": " + std::string(st.message()));

  const sim::ScenarioPlan& p = s.plan;
  in.candidates.mounting_height_m = p.mounting_height_m;
  in.candidates.on_outline = p.outline;
  in.candidates.outline_spacing_m = p.outline_spacing_m;
  in.candidates.outline_inset_m = p.outline_inset_m;
  in.candidates.on_obstacle_faces = p.obstacle_faces;
  in.candidates.obstacle_face_spacing_m = p.obstacle_face_spacing_m;
  in.candidates.obstacle_face_offset_m = p.obstacle_face_offset_m;
  in.candidates.on_wall_faces = p.wall_faces;
  in.candidates.columns = p.columns;
  in.candidates.explicit_points = p.candidates;
  in.goal.min_anchors = p.min_anchors;
  in.goal.max_hdop = p.max_hdop;
  in.goal.max_range_m = p.max_range_m > 0 ? p.max_range_m : std::numeric_limits<double>::infinity();
  in.grid_m = p.grid_m;
  in.tag_height_m = p.tag_height_m;
  in.first_anchor_id = p.first_anchor_id;
  return in;
}

}  // namespace uwb
