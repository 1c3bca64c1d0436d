// WindowEstimator<D>: the gateway's (and `uwbctl replay --estimator window`'s) estimate of one tag:
// a robust fixed-lag windowed MAP over the last WindowSettings::window_s of ranges.
//
// Model. States ("nodes") x_k = [p_k, v_k] (D = 3: x y z; D = 2: x y at FilterSettings::
// fixed_height_m) every node_spacing_s; a range at time t refers to the node before it,
// p(t) = p_k + v_k (t - t_k). Between nodes a constant-velocity prior (white acceleration,
// FilterSettings::accel_noise_mps2; after a gap longer than coast_flag_s the decaying-velocity
// model with coast_velocity_decay_s, core/estimation/motion_model.h). The oldest node carries a
// Gaussian prior: the acquisition fix at first, then the marginal (Schur complement, linearised at
// the current solution) of each node that leaves the window.
// Robust ranges, no diagnostics needed: a skewed loss on r = measured - predicted in units of an
// adapted sigma, quadratic near zero and Cauchy-like beyond (long residuals, NLOS-like, leave the
// quadratic part sooner and lose weight faster than short ones; WindowSettings), solved by IRLS
// inside relinearised Gauss-Newton with step halving. Where rx - fp power is known (not NaN),
// AssessNlos() inflates the sigma or rejects the range as the tag's EKF does.
// The sigma adapts to the prediction residuals (e^2 - predicted-range variance, trimmed at 2.5
// sigma, exponentially averaged, floored at WindowSettings::min_sigma_m), so the reported
// covariance follows the ranges' real spread.
// Solve. Normal equations are block tridiagonal (S = 2D): BlockTridiagonalCholesky, O(nodes S^3).
// A full solve runs when a range opens a new node; ranges that join the head node in between update
// the head only (its marginal information from the last solve plus the new ranges, relinearised),
// so the published estimate is always at the head (no lag) and costs O(S^3) per range there.
// Under-determined (fewer than D anchors within sparse_window_s): when the heard ranges are still,
// each new node gets a tight zero-velocity prior (hold); otherwise the motion into it is the
// decaying-velocity model with coast_velocity_decay_s, with a single anchor heard also a loose
// zero-velocity prior (damp, WindowSettings::damp_velocity_sigma_mps), so the velocity along the
// unobserved direction dies away; the position covariance keeps growing through the motion noise
// along it.
// Ranges move an under-determined node only along what they observe: along the directions its
// ranges do not observe it is tied (sigma 5 cm) to its position predicted when it opened (the
// EKF's gain projection). Its reported position covariance is floored along those directions by a
// doubt growing ballistically at the speed the tag had (the fastest over-determined node in the
// window, at least init_velocity_sigma_mps / 2) or diffusing (hold_diffusion_m2ps) while held still,
// capped by the bounds' size; a track whose head sigma exceeds lost_max_sigma_m is dropped (no fix
// reported) and re-acquired when enough anchors are heard again.
// In 3-D z is also held near the height of the last observed solve (sigma range_sigma_m).
// Per-anchor biases (FilterSettings::bias_*; AnchorErrorModel's rule: time constant bias_learn_s,
// pull to 0 over bias_prior_s, clamp [bias_min_m, bias_max_m]) are learnt from the post-fit
// residuals of each node leaving the window (smoothed with window_s of later ranges) when it was
// over-determined (more than D anchors), moving (smoothed speed above still_speed_mps) and
// consistent (no range down-weighted, mean squared normalised residual < 1.5); new ranges are
// corrected by them.
// Site bounds (optional): nodes outside the floor polygon / height range are pulled back by a soft
// penalty; fixes outside are refused; in 2-D two anchors initialise when only one of the two circle
// intersections is inside the bounds.
// Acquisition: Acquire() (core/estimation/acquisition.h) over the latest range of each anchor within
// init_window_s, as the EKF does; re-acquisition when the head sigma exceeds reacquire_sigma_m and a
// fix is available, when nothing was fused for gate_recovery_s while ranges arrive, and after
// track_timeout_s without ranges.
//
// Time: t_ns, the caller's monotonic nanoseconds (as TagTracker). Ranges older than the head node
// are kRejectedStale. Frame: site frame, metres.
// Memory: fixed size, no heap after construction: sizeof(WindowEstimator<3>) <= kWindowBytesLimit
// (static_assert in the .cpp); solver scratch is thread_local, shared by all estimators of a thread.
// Ownership: the AnchorTable is borrowed and must outlive the estimator. Thread-safety: none.
#pragma once

#include <array>
#include <bitset>
#include <cstddef>
#include <cstdint>
#include <variant>

#include <Eigen/Core>

#include "core/common/status.h"
#include "core/estimation/acquisition.h"
#include "core/estimation/anchor_table.h"
#include "core/estimation/filter_settings.h"
#include "core/estimation/tag_tracker.h"  // RangeObservation, MeasurementStatus, TrackState (public types only)
#include "core/geometry/site_bounds.h"
#include "daemon/estimation/window/window_settings.h"

namespace uwb {

inline constexpr int kMaxWindowNodes = 32;
inline constexpr int kMaxWindowRanges = 560;
// Issue 11's per-tag budget; with 64 anchors (kMaxAnchors) the bias state is 8 bytes per anchor.
inline constexpr size_t kWindowBytesLimit = 16 * 1024;

// Counters beyond TrackerCounters (which count one result per range as the EKF does; a range whose
// robust weight ends below reject_weight counts as rejected_gate).
struct WindowCounters {
  uint64_t ranges_in_window = 0;  // ranges that took part in a solve
  uint64_t down_weighted = 0;     // final robust weight < 0.5 (includes the rejected)
  uint64_t full_solves = 0;
  uint64_t head_updates = 0;
  uint64_t iterations = 0;
  uint64_t marginalised = 0;      // nodes moved into the prior
  uint64_t held_nodes = 0;        // under-determined nodes held still
  uint64_t damped_nodes = 0;      // under-determined nodes with damped (decaying) velocity
  uint64_t bounds_penalised = 0;  // solves in which some node was outside the bounds
  uint64_t bias_samples = 0;      // ranges that taught an anchor bias
  uint64_t too_uncertain = 0;     // under-determined tracks dropped (head sigma > lost_max_sigma_m)
};

// A node leaving the window (smoothed with window_s of later ranges), for the offline smoother.
struct SmoothedNode {
  int64_t t_ns = 0;
  Eigen::Matrix<double, 6, 1> x = Eigen::Matrix<double, 6, 1>::Zero();  // p (D), v (D), rest 0
  int dimensions = 3;
};

template <int D>
class WindowEstimator {
 public:
  static constexpr int S = 2 * D;
  using State = Eigen::Matrix<double, S, 1>;
  using Block = Eigen::Matrix<double, S, S>;
  using Pos = Eigen::Matrix<double, D, 1>;

  // `anchors` borrowed. Invalid settings fall back to the defaults; status() reports it.
  WindowEstimator(const AnchorTable* anchors, const FilterSettings& settings, const WindowSettings& window = {});

  // New settings; the track is kept unless mode or height changed. kInvalidArgument keeps the old.
  Status Configure(const FilterSettings& settings, const WindowSettings& window);
  // Copies `bounds`; an invalid SiteBounds (fails Validate()) is refused with its status.
  Status SetBounds(const SiteBounds& bounds);
  const Status& status() const { return status_; }
  const AnchorTable* anchors() const { return anchors_; }
  const SiteBounds& bounds() const { return bounds_; }

  // One batch of ranges (usually one RangeReport / one epoch; need not share t_ns, must be in time
  // order). Solves once after the batch. `statuses` may be null, else receives n records (after the
  // solve: innovation = measured - solved, test_ratio = (innovation / sigma)^2 / gate_sigma^2).
  // Returns how many were fused (weight >= reject_weight). Never allocates.
  size_t UpdateBatch(const RangeObservation* obs, size_t n, MeasurementStatus* statuses);
  MeasurementStatus Update(const RangeObservation& obs);

  bool has_fix() const { return has_fix_; }
  // The head state at the time of the latest range (position, velocity, covariance of the position).
  TrackState state() const;
  // The head state extrapolated with the motion model to t_ns (covariance grown by its noise).
  TrackState PredictTo(int64_t t_ns) const;
  const TrackerCounters& counters() const { return counters_; }
  const WindowCounters& window_counters() const { return window_counters_; }
  // Adapted LOS range sigma, metres.
  double sigma_m() const { return sigma_m_; }
  // Learnt range bias of an anchor, metres (subtracted from its ranges; 0 for an unknown index).
  double anchor_bias_m(uint16_t anchor_index) const {
    return anchor_index < kMaxAnchors ? double(bias_m_[anchor_index]) : 0.0;
  }
  int node_count() const { return node_count_; }
  int range_count() const { return range_count_; }

  // Offline smoothing: when set, every node that leaves the window (and, on FlushSmoothed(), every
  // node still in it) is passed to `sink(context, node)`.
  using SmoothSink = void (*)(void* context, const SmoothedNode& node);
  void SetSmoothSink(SmoothSink sink, void* context) {
    sink_ = sink;
    sink_context_ = context;
  }
  void FlushSmoothed();

  void Reset();

 private:
  struct Node {
    int64_t t_ns = 0;
    State x = State::Zero();
    uint16_t ranges = 0;     // its ranges: the next `ranges` entries of ranges_
    uint8_t hold = 0;        // 0 none, 1 decaying velocity, 2 hold still, 3 decaying + velocity prior
    // Under-determined (hold 1, 3): its position predicted from the node before when it opened;
    // along the directions its ranges do not observe the node is tied to it (as the EKF's gain
    // projection: ranges move an under-determined track only along what they observe).
    std::array<float, D> tie{};
  };
  struct StoredRange {       // 16 bytes
    float dt_s = 0;          // range time minus its node's time
    float range_m = 0;       // bias-corrected
    float sigma_scale = 1;   // NLOS inflation
    uint16_t anchor = 0;
    uint8_t flags = 0;       // bit 0: down-weighted, bit 1: rejected (last solve)
    uint8_t pad = 0;
  };

  struct Motion {
    Block f = Block::Identity();
    Block qi = Block::Zero();  // inverse process noise
  };
  // CV, or the decaying-velocity model when `damp` or after a gap longer than coast_flag_s.
  Motion MotionBetween(double dt_s, bool damp) const;
  Block ProcessNoise(double dt_s) const;
  Eigen::Vector3d Position3(const State& x, double dt_s) const;
  // Adds one plausible range to the window (opening a node as needed). False when stale.
  bool AddToWindow(const RangeObservation& obs, double range_m, double sigma_scale);
  void OpenNode(int64_t t_ns);
  void Marginalise();
  void FullSolve();
  void HeadUpdate(int first_range);
  // Factors of node k alone (prior if k == 0, its ranges, hold, bounds) at state x: adds to h, b
  // (b = minus the gradient) when non-null; returns the cost. `first_range`: its first range index.
  double NodeFactors(int k, int first_range, const State& x, Block* h, State* b) const;
  // The motion factor between nodes k and k + 1 at states xk, xk1; adds to the blocks when non-null.
  double MotionFactor(int k, const State& xk, const State& xk1, Block* hkk, Block* hk1k1, Block* lower,
                      State* bk, State* bk1) const;
  // The tie of an under-determined node (Node::tie) along the directions its ranges do not observe.
  double TieFactor(const Node& node, int first_range, const State& x, Block* h, State* b) const;
  double RangeFactor(const StoredRange& r, const State& x, Block* h, State* b) const;
  void SetHead(const Block& head_information);
  // Under-determined head: the position covariance along the directions no heard anchor observes
  // is floored at a "doubt" that grows ballistically at the speed the tag had when the anchors were
  // lost (at least init_velocity_sigma_mps / 2), or diffuses (hold_diffusion_m2ps) while held still,
  // capped by the size of the site bounds; as the tag's EKF (TagTracker::DoubtVariance).
  void FloorUnobservedDoubt();
  void AdaptSigma(const StoredRange& r, int64_t t_ns);
  bool TryAcquire(int64_t t_ns);
  bool TwoAnchorFix(int64_t t_ns, Eigen::Vector3d* position, Eigen::Matrix3d* covariance) const;
  bool InBounds(const Eigen::Vector3d& p) const;
  void InitialiseAt(int64_t t_ns, const Eigen::Vector3d& position, const Eigen::Matrix3d& covariance);
  uint8_t SparseHold(int64_t t_ns) const;
  void CheckRecovery(int64_t t_ns);
  void FillStatus(const StoredRange& r, const State& x, MeasurementStatus* st) const;
  // Post-fit residuals of the node leaving the window (smoothed with window_s of later ranges)
  // teach the per-anchor biases (AnchorErrorModel::LearnBias's rule) when the node moved, was
  // over-determined and its ranges fit (mean squared normalised residual < 1.5, none down-weighted).
  void LearnBiases(int first_range, const Node& node);
  double HeadSigma() const;
  void DropFix();

  const AnchorTable* anchors_;
  FilterSettings settings_;
  WindowSettings window_;
  SiteBounds bounds_;
  bool have_bounds_ = false;
  Status status_;
  TrackerCounters counters_;
  WindowCounters window_counters_;

  std::array<Node, kMaxWindowNodes> nodes_{};
  int node_count_ = 0;
  std::array<StoredRange, kMaxWindowRanges> ranges_{};
  int range_count_ = 0;
  State prior_mean_ = State::Zero();  // prior on nodes_[0]
  Block prior_info_ = Block::Zero();
  Block head_info_ = Block::Zero();   // marginal information of the head node
  Block head_cov_ = Block::Zero();
  State head_x_ = State::Zero();      // head state at head_t_ns_
  int64_t head_t_ns_ = 0;             // latest range time
  bool has_fix_ = false;
  double sigma_m_ = 0.1;
  int64_t last_fused_ns_ = 0;
  int64_t last_range_ns_ = 0;
  bool have_range_time_ = false;
  double held_height_m_ = 0;          // 3-D: head z of the last solve that observed it
  bool have_height_ = false;
  bool pending_full_ = false;         // a node opened since the last full solve
  uint64_t window_seq_ = 0;           // ranges ever added to the window
  bool doubt_active_ = false;         // the head is under-determined; the doubt below applies
  bool doubt_still_ = false;
  int64_t doubt_since_ns_ = 0;
  double doubt_var_m2_ = 0;           // doubt variance at doubt_since_ns_
  double doubt_speed_mps_ = 0;
  double last_speed_mps_ = 0;         // head speed of the last over-determined solve
  double bounds_cap_m2_ = 1e30;       // no doubt exceeds the floor's extent
  std::array<float, kMaxAnchors> bias_m_{};        // learnt per-anchor range bias, metres
  // Time of each anchor's last bias sample in 100 us units, modulo 2^32 (about 5 days: the step is
  // capped at kBiasLearnMaxStepS, so only the difference to the next sample matters), and whether
  // the anchor has one.
  std::array<uint32_t, kMaxAnchors> bias_t_100us_{};
  std::bitset<kMaxAnchors> bias_seen_;
  AcquisitionBuffer buffer_;
  SmoothSink sink_ = nullptr;
  void* sink_context_ = nullptr;
};

// Either dimension, chosen by FilterSettings::mode (as TagTracker is), behind one interface.
class WindowTracker {
 public:
  WindowTracker(const AnchorTable* anchors, const FilterSettings& settings, const WindowSettings& window = {});
  Status Configure(const FilterSettings& settings, const WindowSettings& window);
  Status Configure(const FilterSettings& settings) { return Configure(settings, window_); }
  Status SetBounds(const SiteBounds& bounds);
  size_t UpdateBatch(const RangeObservation* obs, size_t n, MeasurementStatus* statuses);
  MeasurementStatus Update(const RangeObservation& obs);
  bool has_fix() const;
  TrackState state() const;
  TrackState PredictTo(int64_t t_ns) const;
  const TrackerCounters& counters() const;
  const WindowCounters& window_counters() const;
  double sigma_m() const;
  void SetSmoothSink(WindowEstimator<3>::SmoothSink sink, void* context);
  void FlushSmoothed();
  void Reset();
  const FilterSettings& settings() const { return settings_; }

 private:
  FilterSettings settings_;
  WindowSettings window_;
  // The active dimension only (memory: the larger of the two, not their sum).
  std::variant<WindowEstimator<2>, WindowEstimator<3>> e_;
};

extern template class WindowEstimator<2>;
extern template class WindowEstimator<3>;

}  // namespace uwb
