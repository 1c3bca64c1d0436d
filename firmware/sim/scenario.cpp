#include "firmware/sim/scenario.h"

#include "firmware/sim/airtime.h"

#include <algorithm>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <toml++/toml.h>
#include <utility>

namespace uwb::sim {
namespace {

// Internal: thrown by the checkers below, caught in ParseScenario (never leaves this file).
struct Fail {
  int line, column;
  std::string key, message;
};

[[noreturn]] void FailAt(const toml::node* n, const std::string& key, const std::string& msg) {
  const toml::source_region r = n ? n->source() : toml::source_region{};
  throw Fail{static_cast<int>(r.begin.line), static_cast<int>(r.begin.column), key, msg};
}

class Table {
 public:
  Table(const toml::table& t, std::string path) : t_(t), path_(std::move(path)) {}

  // Every key must be in `allowed`.
  void Only(std::initializer_list<std::string_view> allowed) const {
    for (const auto& [k, v] : t_) {
      if (std::find(allowed.begin(), allowed.end(), k.str()) == allowed.end()) {
        FailAt(&v, Key(k.str()), "unknown key");
      }
    }
  }
  std::string Key(std::string_view k) const { return path_.empty() ? std::string(k) : path_ + "." + std::string(k); }
  const toml::node* Get(std::string_view k) const { return t_.get(k); }
  const toml::node* Require(std::string_view k) const {
    const toml::node* n = t_.get(k);
    if (!n) FailAt(&t_, Key(k), "required key missing");
    return n;
  }

  double Number(std::string_view k, double def, double lo, double hi) const {
    const toml::node* n = Get(k);
    return n ? NumberOf(n, Key(k), lo, hi) : def;
  }
  static double NumberOf(const toml::node* n, const std::string& key, double lo, double hi) {
    if (!n->is_number()) FailAt(n, key, "expected a number");
    const double v = n->value<double>().value_or(0);
    if (!(v >= lo && v <= hi)) {
      std::ostringstream m;
      m << "value " << v << " out of range [" << lo << ", " << hi << "]";
      FailAt(n, key, m.str());
    }
    return v;
  }
  int64_t Integer(std::string_view k, int64_t def, int64_t lo, int64_t hi) const {
    const toml::node* n = Get(k);
    if (!n) return def;
    if (!n->is_integer()) FailAt(n, Key(k), "expected an integer");
    const int64_t v = n->value<int64_t>().value_or(0);
    if (v < lo || v > hi) {
      FailAt(n, Key(k), "value " + std::to_string(v) + " out of range [" + std::to_string(lo) + ", " +
                            std::to_string(hi) + "]");
    }
    return v;
  }
  bool Bool(std::string_view k, bool def) const {
    const toml::node* n = Get(k);
    if (!n) return def;
    if (!n->is_boolean()) FailAt(n, Key(k), "expected true or false");
    return n->value<bool>().value_or(def);
  }
  std::string String(std::string_view k, const std::string& def) const {
    const toml::node* n = Get(k);
    if (!n) return def;
    if (!n->is_string()) FailAt(n, Key(k), "expected a string");
    return n->value<std::string>().value_or(def);
  }
  // One of `choices` by name: the value paired with it (`def` when the key is absent).
  template <typename E>
  E Pick(std::string_view k, std::initializer_list<std::pair<std::string_view, E>> choices, E def) const {
    const toml::node* n = Get(k);
    if (!n) return def;
    const std::string s = String(k, "");
    std::string list;
    for (const auto& [name, value] : choices) {
      if (s == name) return value;
      list += (list.empty() ? "\"" : ", \"") + std::string(name) + "\"";
    }
    FailAt(n, Key(k), "\"" + s + "\" is not one of " + list);
  }
  // [x, y] (z = z2d) or [x, y, z] when allow2 is true, else exactly [x, y, z].
  static Eigen::Vector3d VecOf(const toml::node* n, const std::string& key, bool allow2, double z2d,
                               double lo = -1e4, double hi = 1e4) {
    const toml::array* a = n->as_array();
    if (!a || !(a->size() == 3 || (allow2 && a->size() == 2))) {
      FailAt(n, key, allow2 ? "expected [x, y] or [x, y, z]" : "expected [x, y, z]");
    }
    Eigen::Vector3d v(0, 0, z2d);
    for (size_t i = 0; i < a->size(); ++i) v[static_cast<int>(i)] = NumberOf(a->get(i), key + "[" + std::to_string(i) + "]", lo, hi);
    return v;
  }
  Eigen::Vector3d Vec(std::string_view k, bool allow2, double z2d, const Eigen::Vector3d& def) const {
    const toml::node* n = Get(k);
    return n ? VecOf(n, Key(k), allow2, z2d) : def;
  }
  Eigen::Vector2d Vec2(std::string_view k) const {
    const toml::node* n = Require(k);
    const toml::array* a = n->as_array();
    if (!a || a->size() != 2) FailAt(n, Key(k), "expected [x, y]");
    return {NumberOf(a->get(0), Key(k) + "[0]", -1e4, 1e4), NumberOf(a->get(1), Key(k) + "[1]", -1e4, 1e4)};
  }
  const toml::table& raw() const { return t_; }

 private:
  const toml::table& t_;
  std::string path_;
};

// Each element of the array of tables `name`, wrapped with its path.
template <typename F>
void ForEachTable(const toml::table& root, std::string_view name, F&& f) {
  const toml::node* n = root.get(name);
  if (!n) return;
  const toml::array* a = n->as_array();
  if (!a) FailAt(n, std::string(name), "expected an array of tables ([[" + std::string(name) + "]])");
  for (size_t i = 0; i < a->size(); ++i) {
    const toml::node* e = a->get(i);
    const std::string path = std::string(name) + "[" + std::to_string(i) + "]";
    if (!e->is_table()) FailAt(e, path, "expected a table");
    f(Table(*e->as_table(), path), e);
  }
}

const toml::table* SubTable(const toml::table& root, std::string_view name) {
  const toml::node* n = root.get(name);
  if (!n) return nullptr;
  if (!n->is_table()) FailAt(n, std::string(name), "expected a table ([" + std::string(name) + "])");
  return n->as_table();
}

ObstacleRf ReadRf(const Table& t) {
  ObstacleRf rf;
  rf.attenuation_db = t.Number("attenuation_db", rf.attenuation_db, 0, 100);
  rf.fp_extra_db = t.Number("fp_extra_db", rf.fp_extra_db, 0, 100);
  rf.bias_min_m = t.Number("bias_min_m", rf.bias_min_m, 0, 10);
  rf.bias_max_m = t.Number("bias_max_m", rf.bias_max_m, 0, 10);
  if (rf.bias_max_m < rf.bias_min_m) FailAt(t.Get("bias_max_m"), t.Key("bias_max_m"), "must be >= bias_min_m");
  rf.bias_corr_m = t.Number("bias_corr_m", rf.bias_corr_m, 0, 1000);
  return rf;
}

void ReadBoard(const Table& t, ScenarioBoard& b, std::set<int64_t>& ids) {
  const toml::node* idn = t.Require("id");
  b.id = static_cast<uint32_t>(t.Integer("id", 0, 1, 65534));
  if (!ids.insert(b.id).second) FailAt(idn, t.Key("id"), "duplicate board id " + std::to_string(b.id));
  if (t.Get("tx_antenna_delay_ticks")) b.tx_antenna_delay_ticks = t.Number("tx_antenna_delay_ticks", 0, 15000, 18000);
  if (t.Get("rx_antenna_delay_ticks")) b.rx_antenna_delay_ticks = t.Number("rx_antenna_delay_ticks", 0, 15000, 18000);
  if (t.Get("clock_ppm")) b.clock_ppm = t.Number("clock_ppm", 0, -20, 20);
  b.range_bias_m = t.Number("range_bias_m", 0, -10, 10);
}

void ReadPhy(const Table& t, hal::PhyConfig& phy) {
  t.Only({"channel", "prf_mhz", "preamble_length", "preamble_code", "sfd", "data_rate", "phr_rate",
          "sts_length"});
  const int64_t ch = t.Integer("channel", phy.channel, 5, 9);
  if (ch != 5 && ch != 9) FailAt(t.Get("channel"), t.Key("channel"), "channel must be 5 or 9");
  phy.channel = static_cast<uint8_t>(ch);
  const int64_t prf = t.Integer("prf_mhz", 64, 16, 64);
  if (prf != 16 && prf != 64) FailAt(t.Get("prf_mhz"), t.Key("prf_mhz"), "prf_mhz must be 16 or 64");
  phy.prf = prf == 16 ? hal::Prf::k16MHz : hal::Prf::k64MHz;
  phy.preamble_length = static_cast<uint16_t>(t.Integer("preamble_length", phy.preamble_length, 32, 4096));
  phy.preamble_code = static_cast<uint8_t>(t.Integer("preamble_code", prf == 16 ? 3 : phy.preamble_code, 1, 24));
  phy.sfd = t.Pick<hal::SfdType>("sfd",
                                  {{"ieee8", hal::SfdType::kIeee8},
                                   {"dw8", hal::SfdType::kDecawave8},
                                   {"dw16", hal::SfdType::kDecawave16},
                                   {"ieee4z8", hal::SfdType::kIeee4z8}},
                                  hal::SfdType::kDecawave8);
  phy.data_rate = t.Pick<hal::DataRate>(
      "data_rate", {{"850k", hal::DataRate::k850kbps}, {"6m8", hal::DataRate::k6M8bps}}, hal::DataRate::k6M8bps);
  phy.phr_rate = t.Pick<hal::PhrRate>(
      "phr_rate", {{"standard", hal::PhrRate::kStandard}, {"data", hal::PhrRate::kDataRate}}, hal::PhrRate::kStandard);
  phy.sts_length = static_cast<uint16_t>(t.Integer("sts_length", 0, 0, 2048));
  const Status s = ValidatePhy(phy);
  if (!s.ok()) FailAt(&t.raw(), "phy", s.message());
}

void ReadChannel(const Table& t, ChannelParams& c) {
  t.Only({"tx_power_dbm", "path_loss_1m_db", "path_loss_exponent", "range_noise_m", "power_bias",
          "los_fp_gap_db", "fading_db", "diag_noise_db", "clock_offset_noise_ppm", "sensitivity_dbm",
          "per_slope_db", "detect_margin_db", "interference_floor_dbm", "capture", "capture_margin_db",
          "outlier_rate", "outlier_min_m", "outlier_max_m"});
  c.tx_power_dbm = t.Number("tx_power_dbm", c.tx_power_dbm, -60, 20);
  c.path_loss_1m_db = t.Number("path_loss_1m_db", c.path_loss_1m_db, 0, 100);
  c.path_loss_exponent = t.Number("path_loss_exponent", c.path_loss_exponent, 1, 6);
  c.range_noise_m = t.Number("range_noise_m", c.range_noise_m, 0, 1);
  c.power_bias = t.Bool("power_bias", c.power_bias);
  c.los_fp_gap_db = t.Number("los_fp_gap_db", c.los_fp_gap_db, 0, 30);
  c.fading_db = t.Number("fading_db", c.fading_db, 0, 20);
  c.diag_noise_db = t.Number("diag_noise_db", c.diag_noise_db, 0, 10);
  c.clock_offset_noise_ppm = t.Number("clock_offset_noise_ppm", c.clock_offset_noise_ppm, 0, 5);
  c.sensitivity_dbm = t.Number("sensitivity_dbm", c.sensitivity_dbm, -130, -50);
  c.per_slope_db = t.Number("per_slope_db", c.per_slope_db, 0.01, 20);
  c.detect_margin_db = t.Number("detect_margin_db", c.detect_margin_db, 0, 30);
  c.interference_floor_dbm = t.Number("interference_floor_dbm", c.interference_floor_dbm, -150, -50);
  c.capture = t.Bool("capture", c.capture);
  c.capture_margin_db = t.Number("capture_margin_db", c.capture_margin_db, 0, 60);
  c.outlier_rate = t.Number("outlier_rate", c.outlier_rate, 0, 1);
  c.outlier_min_m = t.Number("outlier_min_m", c.outlier_min_m, 0, 100);
  c.outlier_max_m = t.Number("outlier_max_m", c.outlier_max_m, 0, 100);
  if (c.outlier_max_m < c.outlier_min_m) {
    const char* k = t.Get("outlier_max_m") ? "outlier_max_m" : "outlier_min_m";
    FailAt(t.Get(k), t.Key(k), "outlier_max_m must be >= outlier_min_m");
  }
}

void ReadTag(const Table& t, ScenarioTag& tag, std::set<int64_t>& ids) {
  t.Only({"id", "motion", "position", "points", "speed_mps", "loop", "dwell_s", "dwell_jitter_s", "box_min",
          "box_max", "seed", "height_m", "clock_ppm", "tx_antenna_delay_ticks", "rx_antenna_delay_ticks",
          "range_bias_m"});
  ReadBoard(t, tag, ids);
  MotionSpec& m = tag.motion;
  t.Require("motion");
  m.kind = t.Pick<MotionKind>("motion",
                              {{"static", MotionKind::kStatic},
                               {"waypoints", MotionKind::kWaypoints},
                               {"stops", MotionKind::kStops},
                               {"random_walk", MotionKind::kRandomWalk},
                               {"stop_and_go", MotionKind::kStopAndGo}},
                              MotionKind::kStatic);
  const double h = t.Number("height_m", 0, -10, 100);
  m.speed_mps = t.Number("speed_mps", m.speed_mps, 0.001, 100);
  m.loop = t.Bool("loop", m.loop);
  const toml::node* dwell = t.Get("dwell_s");
  if (dwell && dwell->is_array()) {
    if (m.kind != MotionKind::kStopAndGo) FailAt(dwell, t.Key("dwell_s"), "an array of rests needs motion = \"stop_and_go\"");
    const toml::array& a = *dwell->as_array();
    for (size_t i = 0; i < a.size(); ++i) {
      m.dwells_s.push_back(Table::NumberOf(a.get(i), t.Key("dwell_s") + "[" + std::to_string(i) + "]", 0, 1e6));
    }
  } else {
    m.dwell_s = t.Number("dwell_s", m.dwell_s, 0.001, 1e6);
  }
  m.dwell_jitter_s = t.Number("dwell_jitter_s", 0, 0, 1e6);
  m.seed = static_cast<uint64_t>(t.Integer("seed", static_cast<int64_t>(tag.id), 0, INT64_MAX));
  switch (m.kind) {
    case MotionKind::kStatic:
      m.points = {Table::VecOf(t.Require("position"), t.Key("position"), true, h)};
      break;
    case MotionKind::kWaypoints:
    case MotionKind::kStops:
    case MotionKind::kStopAndGo: {
      const toml::node* n = t.Require("points");
      const toml::array* a = n->as_array();
      if (!a || a->empty()) FailAt(n, t.Key("points"), "expected a non-empty array of points");
      for (size_t i = 0; i < a->size(); ++i) {
        m.points.push_back(Table::VecOf(a->get(i), t.Key("points") + "[" + std::to_string(i) + "]", true, h));
      }
      if (m.kind != MotionKind::kStops && m.points.size() < 2) FailAt(n, t.Key("points"), "a path needs >= 2 points");
      if (!m.dwells_s.empty() && m.dwells_s.size() != m.points.size()) {
        FailAt(t.Get("dwell_s"), t.Key("dwell_s"),
               "expected one rest per point (" + std::to_string(m.points.size()) + "), got " +
                   std::to_string(m.dwells_s.size()));
      }
      break;
    }
    case MotionKind::kRandomWalk:
      m.box_min = Table::VecOf(t.Require("box_min"), t.Key("box_min"), false, 0);
      m.box_max = Table::VecOf(t.Require("box_max"), t.Key("box_max"), false, 0);
      if ((m.box_max - m.box_min).minCoeff() < 0) FailAt(t.Get("box_max"), t.Key("box_max"), "box_max must be >= box_min");
      break;
  }
}

void ReadPlan(const Table& t, ScenarioPlan& p) {
  t.Only({"mounting_height_m", "tag_height_m", "grid_m", "min_anchors", "max_hdop", "max_range_m",
          "planning_margin_db", "outline", "outline_spacing_m", "outline_inset_m", "obstacle_faces",
          "obstacle_face_spacing_m", "obstacle_face_offset_m", "wall_faces", "columns", "candidates", "first_anchor_id"});
  p.given = true;
  p.mounting_height_m = t.Number("mounting_height_m", p.mounting_height_m, 0, 100);
  p.tag_height_m = t.Number("tag_height_m", p.tag_height_m, 0, 100);
  p.grid_m = t.Number("grid_m", p.grid_m, 0.05, 100);
  p.min_anchors = static_cast<int>(t.Integer("min_anchors", p.min_anchors, 3, 32));
  p.max_hdop = t.Number("max_hdop", p.max_hdop, 0.1, 1000);
  p.max_range_m = t.Number("max_range_m", p.max_range_m, 0, 10000);
  p.planning_margin_db = t.Number("planning_margin_db", p.planning_margin_db, 0, 60);
  p.outline = t.Bool("outline", p.outline);
  p.outline_spacing_m = t.Number("outline_spacing_m", p.outline_spacing_m, 0.1, 1000);
  p.outline_inset_m = t.Number("outline_inset_m", p.outline_inset_m, 0, 100);
  p.obstacle_faces = t.Bool("obstacle_faces", p.obstacle_faces);
  p.obstacle_face_spacing_m = t.Number("obstacle_face_spacing_m", p.obstacle_face_spacing_m, 0.1, 1000);
  p.obstacle_face_offset_m = t.Number("obstacle_face_offset_m", p.obstacle_face_offset_m, 0, 100);
  p.wall_faces = t.Bool("wall_faces", p.wall_faces);
  p.first_anchor_id = static_cast<uint32_t>(t.Integer("first_anchor_id", p.first_anchor_id, 1, 65534));
  const auto points = [&](std::string_view key, bool three, auto&& add) {
    const toml::node* n = t.Get(key);
    if (!n) return;
    const toml::array* a = n->as_array();
    if (!a) FailAt(n, t.Key(key), three ? "expected [[x, y, z], ...]" : "expected [[x, y], ...]");
    for (size_t i = 0; i < a->size(); ++i) {
      const std::string k = t.Key(key) + "[" + std::to_string(i) + "]";
      const toml::array* e = a->get(i)->as_array();
      if (!e || e->size() != (three ? 3u : 2u)) FailAt(a->get(i), k, three ? "expected [x, y, z]" : "expected [x, y]");
      add(Table::VecOf(a->get(i), k, !three, 0));
    }
  };
  points("columns", false, [&](const Eigen::Vector3d& v) { p.columns.push_back(v.head<2>()); });
  points("candidates", true, [&](const Eigen::Vector3d& v) { p.candidates.push_back(v); });
}

Scenario Build(const toml::table& root, std::string_view file) {
  Scenario s;
  s.file = std::string(file);
  Table(root, "").Only({"site", "walls", "obstacles", "anchors", "tags", "phy", "channel", "sim", "ranging", "plan"});
  if (const toml::table* site = SubTable(root, "site")) {
    Table t(*site, "site");
    t.Only({"name", "size_m", "floor"});
    s.name = t.String("name", "");
    s.size_m = t.Vec("size_m", true, 3.0, s.size_m);
    if (const toml::node* n = t.Get("floor")) {
      const toml::array* a = n->as_array();
      if (!a || a->size() < 3 || a->size() > 16) FailAt(n, t.Key("floor"), "expected 3 to 16 points [x, y]");
      for (size_t i = 0; i < a->size(); ++i) {
        const std::string key = t.Key("floor") + "[" + std::to_string(i) + "]";
        const toml::array* p = a->get(i)->as_array();
        if (!p || p->size() != 2) FailAt(a->get(i), key, "expected [x, y]");
        s.floor.push_back(Table::VecOf(a->get(i), key, true, 0).head<2>());
      }
    }
  }
  ForEachTable(root, "walls", [&](const Table& t, const toml::node*) {
    t.Only({"from", "to", "height_m", "attenuation_db", "fp_extra_db", "bias_min_m", "bias_max_m", "bias_corr_m"});
    Wall w;
    w.a = t.Vec2("from");
    w.b = t.Vec2("to");
    w.height_m = t.Number("height_m", w.height_m, 0, 100);
    w.rf = ReadRf(t);
    s.walls.push_back(w);
  });
  ForEachTable(root, "obstacles", [&](const Table& t, const toml::node*) {
    t.Only({"min", "max", "attenuation_db", "fp_extra_db", "bias_min_m", "bias_max_m", "bias_corr_m"});
    Box b;
    b.min = Table::VecOf(t.Require("min"), t.Key("min"), false, 0);
    b.max = Table::VecOf(t.Require("max"), t.Key("max"), false, 0);
    if ((b.max - b.min).minCoeff() < 0) FailAt(t.Get("max"), t.Key("max"), "max must be >= min");
    b.rf = ReadRf(t);
    s.obstacles.push_back(b);
  });
  std::set<int64_t> ids;
  ForEachTable(root, "anchors", [&](const Table& t, const toml::node*) {
    t.Only({"id", "position", "tx_antenna_delay_ticks", "rx_antenna_delay_ticks", "survey_error_m", "clock_ppm",
            "range_bias_m"});
    ScenarioAnchor a;
    ReadBoard(t, a, ids);
    a.position = Table::VecOf(t.Require("position"), t.Key("position"), false, 0);
    a.survey_error_m = t.Vec("survey_error_m", false, 0, a.survey_error_m);
    s.anchors.push_back(a);
  });
  ForEachTable(root, "tags", [&](const Table& t, const toml::node*) {
    ScenarioTag tag;
    ReadTag(t, tag, ids);
    s.tags.push_back(std::move(tag));
  });
  if (const toml::table* phy = SubTable(root, "phy")) ReadPhy(Table(*phy, "phy"), s.phy);
  if (const toml::table* ch = SubTable(root, "channel")) ReadChannel(Table(*ch, "channel"), s.channel);
  if (const toml::table* sim = SubTable(root, "sim")) {
    Table t(*sim, "sim");
    t.Only({"seed", "clock_ppm_spread", "clock_drift_ppm_per_sqrt_s", "antenna_delay_spread_ticks", "diagnostics"});
    s.sim.seed = static_cast<uint64_t>(t.Integer("seed", 1, 0, INT64_MAX));
    s.sim.clock_ppm_spread = t.Number("clock_ppm_spread", s.sim.clock_ppm_spread, 0, 20);
    s.sim.clock_drift_ppm_per_sqrt_s = t.Number("clock_drift_ppm_per_sqrt_s", s.sim.clock_drift_ppm_per_sqrt_s, 0, 1);
    s.sim.antenna_delay_spread_ticks = t.Number("antenna_delay_spread_ticks", s.sim.antenna_delay_spread_ticks, 0, 500);
    s.sim.diagnostics = t.Bool("diagnostics", s.sim.diagnostics);
  }
  if (const toml::table* r = SubTable(root, "ranging")) {
    Table t(*r, "ranging");
    t.Only({"method", "rate_hz"});
    s.ranging.method = t.Pick<RangingMethod>("method",
                                             {{"one-to-many", RangingMethod::kOneToMany},
                                              {"ds-twr", RangingMethod::kDsTwr},
                                              {"ss-twr", RangingMethod::kSsTwr}},
                                             RangingMethod::kOneToMany);
    s.ranging.rate_hz = t.Number("rate_hz", s.ranging.rate_hz, 0.01, 1000);
  }
  if (const toml::table* p = SubTable(root, "plan")) ReadPlan(Table(*p, "plan"), s.plan);
  return s;
}

}  // namespace

std::string ScenarioError::ToString() const {
  std::string out = file + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
  if (!key.empty()) out += key + ": ";
  return out + message;
}

ScenarioOrError ParseScenario(std::string_view text, std::string_view file) {
  try {
    const toml::table root = toml::parse(text, file);
    return Build(root, file);
  } catch (const toml::parse_error& e) {
    return ScenarioError{std::string(file), static_cast<int>(e.source().begin.line),
                         static_cast<int>(e.source().begin.column), "", std::string(e.description())};
  } catch (const Fail& f) {
    return ScenarioError{std::string(file), f.line, f.column, f.key, f.message};
  }
}

ScenarioOrError LoadScenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return ScenarioError{path, 0, 0, "", "cannot open file"};
  std::ostringstream ss;
  ss << in.rdbuf();
  return ParseScenario(ss.str(), path);
}

void ApplyOverrides(const ScenarioOverrides& overrides, Scenario& scenario) {
  if (overrides.seed) scenario.sim.seed = *overrides.seed;
  if (overrides.no_diagnostics) scenario.sim.diagnostics = false;
}

Truth::Truth(const Scenario& scenario) {
  for (const ScenarioTag& t : scenario.tags) {
    MotionSpec m = t.motion;
    if (m.kind == MotionKind::kStopAndGo) m.seed = Mix64(m.seed ^ Mix64(scenario.sim.seed));
    tags_.emplace_back(t.id, std::make_shared<TagMotion>(std::move(m)));
  }
}

std::shared_ptr<TagMotion> Truth::motion(uint32_t id) const {
  for (const auto& [tid, m] : tags_) {
    if (tid == id) return m;
  }
  return nullptr;
}

std::optional<Eigen::Vector3d> Truth::TagPositionAt(uint32_t id, int64_t t_ns) {
  const std::shared_ptr<TagMotion> m = motion(id);
  if (!m) return std::nullopt;
  return m->PositionAt(static_cast<double>(t_ns) * 1e-9);
}

}  // namespace uwb::sim
