// calibration_bench: the issue 13 solvers (daemon/calibration) on the anchors of the shipped
// paper-room.toml (5 anchors) and warehouse.toml (28 anchors), 3 seeds each. Prints, per case and
// seed, what it measured against the targets; asserts nothing.
//
// Data (daemon/calibration/calibration_synth.h, not the full radio simulation): per pair of anchors
// whose mean rx power is at least -90 dBm (the scenario's channel: tx power, path loss, fading,
// diagnostics noise), `rounds` DS-TWR ranges with the true delay errors, the power-dependent range
// bias of core/ranging/range_bias and Gaussian noise of a per-pair sigma uniform in [2, 6] cm. True
// TX and RX delays each uniform in 16385 +- 30 ticks (the scenario's antenna_delay_spread_ticks
// semantics), so a board's combined error d = TX + RX - 2 x 16385 spans +-60 ticks.
//
// Delays: SolveAntennaDelays with the survey = the true positions plus Gaussian survey error of
// `survey_sigma` per coordinate (0 and 1 cm). Reported: rms of (estimated - true) d over the boards
// (ticks), and the rms over every pair that heard each other of the inter-anchor range bias left
// after the proposed registers are applied, (e_i + e_j)/2 x 4.69 mm with e = d - 2 x (proposed -
// 16385) (cm; includes the rounding to whole register ticks).
// Self-survey: the ranges regenerated with the delay errors left after that calibration, solved
// with no positions, only the frame: origin = first anchor, plus_x = the anchor farthest from it,
// plus_y = the anchor farthest from their line (3-D: among the anchors within 0.5 m of the
// origin's height). Heights-known mode: every anchor's true height given (its vertical error is 0 by
// construction). 3-D mode: only the three frame anchors' heights (the warehouse's anchors are all at
// 7.5 m, coplanar, which 3-D mode reports). Errors against the truth expressed in the same frame:
// horizontal and vertical rms over all anchors, the frame anchors included (cm). Moved anchor: a
// different anchor per seed, 0.5 m horizontally, the survey says where it was. Solve time: wall
// time of one solve (median of 5).
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "core/time/device_time.h"
#include "daemon/calibration/antenna_delay_solver.h"
#include "daemon/calibration/calibration_synth.h"
#include "daemon/calibration/self_survey.h"
#include "firmware/sim/scenario.h"

namespace cal = uwb::calibration;

namespace {

constexpr double kSpreadTicks = 30.0;

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / double(v.size()));
}

template <typename F>
double MedianMs(F&& f) {
  std::vector<double> t;
  for (int k = 0; k < 5; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  return t[2];
}

// Truth in the frame: origin board 0 at x = y = 0, board 1 on +x, board `py` at y > 0.
std::vector<Eigen::Vector3d> InFrame(const std::vector<cal::SynthBoard>& b, size_t py) {
  const Eigen::Vector3d o = b[0].position_m;
  const Eigen::Vector2d dx = (b[1].position_m - o).head<2>().normalized();
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  r.topLeftCorner<2, 2>() << dx.x(), dx.y(), -dx.y(), dx.x();
  std::vector<Eigen::Vector3d> out;
  for (const auto& x : b) out.push_back(r * (x.position_m - Eigen::Vector3d(o.x(), o.y(), 0)));
  if (out[py].y() < 0) {
    for (auto& p : out) p.y() *= -1;
  }
  return out;
}

void SurveyCase(const char* mode_name, const std::vector<cal::SynthBoard>& truth, const std::vector<cal::RangeSample>& ranges,
                cal::SurveyMode mode, size_t py) {
  cal::SurveyConstraints c;
  c.mode = mode;
  c.origin = truth[0].id;
  c.plus_x = truth[1].id;
  c.plus_y = truth[py].id;
  const auto frame = InFrame(truth, py);
  for (size_t k = 0; k < truth.size(); ++k) {
    if (mode == cal::SurveyMode::kHeightsKnown || k == 0 || k == 1 || k == py) c.heights_m.push_back({truth[k].id, truth[k].position_m.z()});
  }
  // 3-D: the mirror hint (other anchors lower than the frame anchors, true in both rooms).
  c.others_below_frame_plane = true;
  uwb::Result<cal::SelfSurvey> s = cal::SolveSelfSurvey(ranges, {}, c);
  const double ms = MedianMs([&] { (void)cal::SolveSelfSurvey(ranges, {}, c).ok(); });
  if (!s.ok()) {
    std::printf("    survey %-13s  not solved: %s\n", mode_name, s.status().ToString().c_str());
    return;
  }
  std::vector<double> h, v;
  for (size_t k = 0; k < truth.size(); ++k) {
    for (const cal::BoardPosition& b : s->boards) {
      if (b.id != truth[k].id) continue;
      h.push_back((b.position_m - frame[k]).head<2>().norm());
      v.push_back(b.position_m.z() - frame[k].z());
    }
  }
  std::printf("    survey %-13s  horiz rms %5.2f cm  vert rms %5.2f cm  (targets 5 / 10)  problems %zu  %.2f ms\n",
              mode_name, 100 * Rms(h), 100 * Rms(v), s->problems.size(), ms);
}

int Case(const std::string& name, int kRounds) {
  const uwb::sim::ScenarioOrError sc = uwb::sim::LoadScenario(std::string(UWB_SCENARIO_DIR) + "/" + name + ".toml");
  if (!sc.ok()) {
    std::fprintf(stderr, "calibration_bench: %s\n", sc.error().ToString().c_str());
    return 1;
  }
  const auto& scen = sc.scenario();
  std::printf("%s: %zu anchors, %d rounds per pair, range noise 2-6 cm, delay spread +-%.0f ticks per register\n",
              name.c_str(), scen.anchors.size(), kRounds, kSpreadTicks);
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    std::mt19937_64 rng(seed * 7919);
    std::uniform_real_distribution<double> u(-kSpreadTicks, kSpreadTicks);
    std::vector<cal::SynthBoard> truth;
    for (const auto& a : scen.anchors) truth.push_back({a.id, a.position, u(rng) + u(rng)});
    // plus_x (index 1): the anchor farthest from the origin (index 0), as docs/calibration.md advises: a
    // short origin - plus_x baseline leaves the frame's rotation uncertain.
    size_t far_x = 1;
    for (size_t k = 2; k < truth.size(); ++k) {
      const double dk = (truth[k].position_m - truth[0].position_m).head<2>().norm();
      if (dk > (truth[far_x].position_m - truth[0].position_m).head<2>().norm()) far_x = k;
    }
    std::swap(truth[1], truth[far_x]);
    cal::SynthOptions syn;
    syn.seed = seed;
    syn.rounds = kRounds;
    syn.noise_min_m = 0.02;
    syn.noise_max_m = 0.06;
    syn.tx_power_dbm = scen.channel.tx_power_dbm;
    syn.path_loss_1m_db = scen.channel.path_loss_1m_db;
    syn.path_loss_exponent = scen.channel.path_loss_exponent;
    syn.fading_db = scen.channel.fading_db;
    syn.diag_noise_db = scen.channel.diag_noise_db;
    syn.min_rx_dbm = -90.0;
    const std::vector<cal::RangeSample> ranges = cal::SynthesizeRanges(truth, syn);
    size_t pairs = 0;
    for (size_t i = 0; i < ranges.size(); i += kRounds) ++pairs;
    std::printf("  seed %llu: %zu pairs heard\n", static_cast<unsigned long long>(seed), pairs);

    std::vector<double> residual_delay(truth.size(), 0.0);
    for (double survey_sigma : {0.0, 0.01}) {
      std::normal_distribution<double> g(0.0, 1.0);
      std::vector<cal::SurveyBoard> survey;
      for (const auto& t : truth) {
        const Eigen::Vector3d err(g(rng), g(rng), g(rng));
        survey.push_back({t.id, t.position_m + survey_sigma * err, 16385, std::nullopt});
      }
      cal::DelayOptions o;
      o.survey_sigma_m = std::max(survey_sigma, 0.002);
      uwb::Result<cal::DelayCalibration> d = cal::SolveAntennaDelays(ranges, survey, o);
      const double ms = MedianMs([&] { (void)cal::SolveAntennaDelays(ranges, survey, o).ok(); });
      if (!d.ok()) {
        std::printf("    delays (survey %.0f cm)  not solved: %s\n", 100 * survey_sigma, d.status().ToString().c_str());
        continue;
      }
      std::vector<double> err, applied;
      int flagged = 0;
      for (size_t k = 0; k < truth.size(); ++k) {
        const cal::BoardDelay& b = d->boards[k];
        err.push_back(b.delay_error_ticks - truth[k].delay_error_ticks);
        applied.push_back(truth[k].delay_error_ticks - 2.0 * (double(b.proposed_register_ticks) - 16385.0));
        flagged += b.flags & (cal::kFlagSuspectPosition | cal::kFlagRejectedPairs) ? 1 : 0;
      }
      std::vector<double> bias;
      for (const cal::PairResidual& p : d->pairs) {
        size_t i = 0, j = 0;
        for (size_t k = 0; k < truth.size(); ++k) {
          if (truth[k].id == p.a) i = k;
          if (truth[k].id == p.b) j = k;
        }
        bias.push_back(0.5 * (applied[i] + applied[j]) * uwb::kMetresPerDeviceTick);
      }
      std::printf("    delays (survey %.0f cm)  rms delay error %5.2f ticks (target 2)  range bias rms %5.2f cm (target 1)"
                  "  flagged %d  %.2f ms\n",
                  100 * survey_sigma, Rms(err), 100 * Rms(bias), flagged, ms);
      if (survey_sigma == 0.0) residual_delay = applied;
    }

    {
      // A moved anchor: the survey puts anchor `mv` (a different one per seed) where it was before it
      // moved 0.5 m horizontally in a direction that changes with the seed (exact survey otherwise).
      const size_t mv = size_t(seed) % truth.size();
      const double angle = 2.1 * double(seed);
      std::vector<cal::SurveyBoard> survey;
      for (const auto& t : truth) survey.push_back({t.id, t.position_m, 16385, std::nullopt});
      const Eigen::Vector3d moved(0.5 * std::cos(angle), 0.5 * std::sin(angle), 0.0);
      survey[mv].position_m = *survey[mv].position_m - moved;
      uwb::Result<cal::DelayCalibration> d = cal::SolveAntennaDelays(ranges, survey, cal::DelayOptions{});
      if (!d.ok()) {
        std::printf("    moved anchor          not solved: %s\n", d.status().ToString().c_str());
      } else {
        int others_flagged = 0;
        std::vector<double> err;
        for (size_t k = 0; k < truth.size(); ++k) {
          const bool suspect = (d->boards[k].flags & cal::kFlagSuspectPosition) != 0;
          if (k != mv) {
            others_flagged += suspect ? 1 : 0;
            err.push_back(d->boards[k].delay_error_ticks - truth[k].delay_error_ticks);
          }
        }
        const cal::BoardDelay& m = d->boards[mv];
        const double disp_err = m.suspected_displacement_m ? (*m.suspected_displacement_m - moved).norm() : -1;
        char disp[48] = "no displacement estimate";
        if (disp_err >= 0) std::snprintf(disp, sizeof disp, "displacement error %5.2f cm", 100 * disp_err);
        std::printf("    moved anchor %-8u flagged %s  %s  other boards flagged %d  their rms delay error %5.2f ticks\n",
                    unsigned(truth[mv].id), (m.flags & cal::kFlagSuspectPosition) ? "yes" : "NO ", disp, others_flagged,
                    Rms(err));
      }
    }

    // Self-survey on calibrated boards (the delay errors left by the exact-survey calibration).
    std::vector<cal::SynthBoard> calibrated = truth;
    for (size_t k = 0; k < truth.size(); ++k) calibrated[k].delay_error_ticks = residual_delay[k];
    cal::SynthOptions syn2 = syn;
    syn2.seed = seed + 1000;
    const auto ranges2 = cal::SynthesizeRanges(calibrated, syn2);
    const Eigen::Vector2d l = (truth[1].position_m - truth[0].position_m).head<2>().normalized();
    // plus_y: the anchor farthest from the origin - plus_x line; for 3-D only among the anchors within
    // 0.5 m of the origin's height (three ceiling anchors span the frame plane, the others hang below
    // it, which is what the mirror hint others_below_frame_plane assumes).
    auto farthest = [&](double max_dz) {
      size_t best = 2;
      double far = -1;
      for (size_t k = 2; k < truth.size(); ++k) {
        if (std::fabs(truth[k].position_m.z() - truth[0].position_m.z()) > max_dz) continue;
        const Eigen::Vector2d v = (truth[k].position_m - truth[0].position_m).head<2>();
        const double dist = std::fabs(v.x() * l.y() - v.y() * l.x());
        if (dist > far) {
          far = dist;
          best = k;
        }
      }
      return best;
    };
    SurveyCase("heights-known", calibrated, ranges2, cal::SurveyMode::kHeightsKnown, farthest(1e9));
    SurveyCase("3-D", calibrated, ranges2, cal::SurveyMode::k3D, farthest(0.5));
  }
  return 0;
}

}  // namespace

int main() {
  int rc = 0;
  for (int rounds : {20, 50, 100}) {
    rc |= Case("paper-room", rounds);
    rc |= Case("warehouse", rounds);
  }
  return rc;
}
