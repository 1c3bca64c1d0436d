// Scenario: a simulated site read from TOML (firmware/sim/scenarios/*.toml).
//
// Tables and keys (every key optional unless marked required; units in the names):
//   [site]      name, size_m = [x, y] or [x, y, z], floor = [[x, y], ...] (3..16 points: the floor
//               polygon, for tools that give trackers site bounds; the simulation ignores it)
//   [[walls]]   from = [x, y] (req), to = [x, y] (req), height_m, attenuation_db, fp_extra_db,
//               bias_min_m, bias_max_m, bias_corr_m (0: one NLOS bias per link; > 0: a smooth
//               field over the crossing point with this correlation length, see propagation.h)
//   [[obstacles]] min = [x, y, z] (req), max = [x, y, z] (req), + the wall RF keys (boxes, racks)
//   [[anchors]] id (req, short address 1..65534), position = [x, y, z] (req),
//               tx_antenna_delay_ticks, rx_antenna_delay_ticks (the board's TRUE delays; default
//               16385 + a random unit spread), survey_error_m = [dx, dy, dz] (configured minus true
//               position), clock_ppm (default random within the spread), range_bias_m (constant
//               added to every range the board takes part in, m; default 0)
//   [[tags]]    id (req), motion = "static" | "waypoints" | "stops" | "random_walk" |
//               "stop_and_go" (req), position = [x, y(, z)] (static), points = [[x, y(, z)], ...]
//               (waypoints, stops, stop_and_go), speed_mps, loop, dwell_s (stop_and_go: a number
//               or one rest per point, 0 = walk through), dwell_jitter_s (stop_and_go: random
//               extra per rest), box_min / box_max = [x, y, z] (random_walk), seed (random_walk;
//               stop_and_go mixes it with [sim] seed),
//               height_m (z of 2-element points; default 0), clock_ppm, *_antenna_delay_ticks,
//               range_bias_m
//   [phy]       channel, prf_mhz (16|64), preamble_length, preamble_code,
//               sfd = "ieee8"|"dw8"|"dw16"|"ieee4z8", data_rate = "850k"|"6m8",
//               phr_rate = "standard"|"data", sts_length
//   [channel]   the fields of ChannelParams, same names (outlier_max_m >= outlier_min_m)
//   [sim]       seed, clock_ppm_spread, clock_drift_ppm_per_sqrt_s, antenna_delay_spread_ticks,
//               diagnostics (false: the radios report no rx/fp power, NaN)
//   [ranging]   method = "one-to-many"|"ds-twr"|"ss-twr", rate_hz
//   [plan]      inputs of `uwbctl plan` (anchor planning; the simulation ignores it), see ScenarioPlan:
//               mounting_height_m, tag_height_m, grid_m, min_anchors, max_hdop, max_range_m,
//               planning_margin_db, outline, outline_spacing_m, outline_inset_m, obstacle_faces,
//               obstacle_face_spacing_m, obstacle_face_offset_m, wall_faces, columns = [[x, y], ...],
//               candidates = [[x, y, z], ...], first_anchor_id
// Unknown keys, wrong types, out-of-range values and duplicate ids are errors that name the file,
// line and key. Not thread-safe (TruthAt drives lazily generated random walks).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "firmware/hal/radio.h"
#include "firmware/sim/motion.h"
#include "firmware/sim/propagation.h"

namespace uwb::sim {

enum class RangingMethod : uint8_t { kOneToMany, kDsTwr, kSsTwr };

struct ScenarioBoard {
  uint32_t id = 0;
  std::optional<double> tx_antenna_delay_ticks;  // true delays, if given
  std::optional<double> rx_antenna_delay_ticks;
  std::optional<double> clock_ppm;
  double range_bias_m = 0;  // added to every range this board takes part in, m
};

struct ScenarioAnchor : ScenarioBoard {
  Eigen::Vector3d position{0, 0, 0};        // true position, m
  Eigen::Vector3d survey_error_m{0, 0, 0};  // configured position = position + survey_error_m
};

struct ScenarioTag : ScenarioBoard {
  MotionSpec motion;
};

struct SimSettings {
  uint64_t seed = 1;
  double clock_ppm_spread = 10.0;             // crystal offsets uniform in +/- this (<= 20)
  double clock_drift_ppm_per_sqrt_s = 0.01;   // random walk of every crystal
  double antenna_delay_spread_ticks = 16.0;   // each true delay uniform in nominal +/- this
  bool diagnostics = true;                    // false: no rx/fp power diagnostics (NaN)
};

struct RangingSettings {
  RangingMethod method = RangingMethod::kOneToMany;
  double rate_hz = 10.0;  // ranging rounds per second per tag
};

// [plan]: where `uwbctl plan` may mount anchors and what it aims for (docs/operations.md). Metres.
struct ScenarioPlan {
  bool given = false;               // the file has a [plan] table
  double mounting_height_m = 3.0;   // z of generated candidates
  double tag_height_m = 1.0;        // z of the evaluation grid
  double grid_m = 1.0;              // evaluation grid spacing
  int min_anchors = 4;              // LOS anchors wanted at every point (3..32)
  double max_hdop = 1.5;            // fixed-height HDOP bound
  double max_range_m = 0;           // 0: the link budget alone decides the range
  double planning_margin_db = 6.0;  // link budget margin of every planning decision
  bool outline = true;              // candidates along the floor outline (the perimeter walls)
  double outline_spacing_m = 2.0;
  double outline_inset_m = 0.3;
  bool obstacle_faces = false;      // candidates along the faces of every obstacle box
  double obstacle_face_spacing_m = 4.0;
  double obstacle_face_offset_m = 0.2;
  bool wall_faces = false;          // candidates on both faces of every [[walls]] (obstacle spacing, offset)
  std::vector<Eigen::Vector2d> columns;    // one candidate each, at mounting height
  std::vector<Eigen::Vector3d> candidates; // explicit candidates, own z
  uint32_t first_anchor_id = 256;   // ids of planned anchors: first_anchor_id, +1, ...
};

struct Scenario {
  std::string file;  // as given to LoadScenario / ParseScenario
  std::string name;
  Eigen::Vector3d size_m{10, 10, 3};
  std::vector<Eigen::Vector2d> floor;  // [site] floor polygon; empty when not given
  std::vector<Wall> walls;
  std::vector<Box> obstacles;
  std::vector<ScenarioAnchor> anchors;
  std::vector<ScenarioTag> tags;
  hal::PhyConfig phy;
  ChannelParams channel;
  SimSettings sim;
  RangingSettings ranging;
  ScenarioPlan plan;
};

struct ScenarioError {
  std::string file;
  int line = 0;    // 1-based; 0 when unknown (e.g. the file cannot be opened)
  int column = 0;
  std::string key;  // dotted path, e.g. "anchors[2].position"; empty for syntax errors
  std::string message;
  // "file:line:column: key: message"
  std::string ToString() const;
};

// Either a Scenario or the first error found.
class ScenarioOrError {
 public:
  ScenarioOrError(Scenario s) : scenario_(std::move(s)) {}       // NOLINT(google-explicit-constructor)
  ScenarioOrError(ScenarioError e) : error_(std::move(e)) {}     // NOLINT(google-explicit-constructor)
  bool ok() const { return !error_.has_value(); }
  const ScenarioError& error() const { return *error_; }
  const Scenario& scenario() const { return scenario_; }
  Scenario& scenario() { return scenario_; }

 private:
  Scenario scenario_;
  std::optional<ScenarioError> error_;
};

ScenarioOrError LoadScenario(const std::string& path);
// `file` names the source in errors.
ScenarioOrError ParseScenario(std::string_view toml_text, std::string_view file);

// Command-line overrides of a loaded scenario (uwbsim --seed, --no-diagnostics).
struct ScenarioOverrides {
  std::optional<uint64_t> seed;  // replaces [sim] seed
  bool no_diagnostics = false;   // forces [sim] diagnostics = false
};
void ApplyOverrides(const ScenarioOverrides& overrides, Scenario& scenario);

// Truth: every tag's motion, queried by tag id.
class Truth {
 public:
  explicit Truth(const Scenario& scenario);
  // Position of tag `id` at simulated time t_ns; nullopt for an unknown id.
  std::optional<Eigen::Vector3d> TagPositionAt(uint32_t id, int64_t t_ns);
  // The motion of tag `id` (shared with the simulated board), or null.
  std::shared_ptr<TagMotion> motion(uint32_t id) const;

 private:
  std::vector<std::pair<uint32_t, std::shared_ptr<TagMotion>>> tags_;
};

}  // namespace uwb::sim
