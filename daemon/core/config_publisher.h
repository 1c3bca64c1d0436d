// ConfigPublisher: what the boards are configured with, and getting it to them — the site settings
// (schedule, PHY, filter), the survey cache, the TDMA plan, config revisions, and every board's push
// with retransmission (RetryBackoff) until its ConfigAck. A push that does not fit one datagram goes
// as its parts (SplitConfigPush); a retransmission resends every part.
//
// A revision is made (durably, through the StoreExecutor) whenever the site config a board would
// get changes: survey edits, approvals and rejections (the anchor list and the tag count), site
// settings. Every approved board with a session is then pushed the new revision; a board that
// refused a revision is not pushed that revision again; a Heartbeat reporting an older revision
// restarts the push. Operator changes that affect boards all come through here (ChangeSurvey,
// SetSiteSettings, DevicesChanged), one at a time (GatewayCore's control queue).
//
// Site bounds: the gateway has one site configuration but several `sites` rows. The bounds that go
// to the boards (ConfigPush.bounds) and to the server estimator (bounds()) are those of the site
// most surveyed anchors belong to (BoundsOfSurvey); a change of them is a survey change (sites are
// created, updated and deleted through ChangeSurvey) and makes a new revision.
//
// Per-tag scheduling (SiteSettings::scheduling.per_tag): every adopted revision (re)configures the
// TagScheduler (the push's anchors, frame, site RF model: the walls and obstacles of the survey's
// site and the scheduling settings' path loss), as does a change of those walls and obstacles; a
// tag's ConfigAck / Heartbeat tells it which revision the tag runs.
// Calls: DeviceRegistry (devices, records, SendDownlink), TagTracking (anchor table, filter
// settings), TagScheduler, StoreExecutor. Time: explicit Now on events, the Clock only in store completions.
// Thread-safety: none; the core thread only.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "daemon/configpush/calibration_plan.h"
#include "daemon/configpush/retry_backoff.h"
#include "daemon/configpush/site_config.h"
#include "daemon/configpush/tdma_plan.h"
#include "daemon/core/clock.h"
#include "daemon/core/device_registry.h"
#include "daemon/core/store_executor.h"
#include "daemon/core/tag_scheduler.h"
#include "daemon/core/tag_tracking.h"

namespace uwb {

class Counter;
class Gauge;
class MetricsRegistry;

// What a survey change reloads: the anchors and the sites (for their bounds).
struct SurveySnapshot {
  std::vector<AnchorRecord> anchors;
  std::vector<SiteRecord> sites;
};
Result<SurveySnapshot> LoadSurvey(Store& store);

class ConfigPublisher {
 public:
  using Done = std::function<void(Result<ControlReply>)>;
  // A survey change run on the store (add, update, delete, import); its output stays with the caller.
  using SurveyChange = std::function<Status(Store&)>;

  ConfigPublisher(BackoffOptions backoff, DeviceRegistry& registry, TagTracking& tracking, TagScheduler& scheduler,
                  StoreExecutor& store, const Clock& clock, MetricsRegistry& metrics);

  // Start-up, before any thread runs (after DeviceRegistry::Load): site settings, survey and latest
  // revision from `store`; a new revision there if the site config changed since.
  Status Load(Store& store, const Now& now);

  int64_t revision() const { return revision_; }
  // The site bounds in the current config (empty: none). Changes with ChangeSurvey.
  const SiteBounds& bounds() const { return bounds_; }
  const SiteSettings& site() const { return site_; }
  size_t anchor_rows() const { return anchors_.size(); }
  const std::vector<AnchorRecord>& survey() const { return anchors_; }

  // Operator changes (`done` once durable).
  void ChangeSurvey(SurveyChange change, Done done);
  void SetSiteSettings(const std::string& json, Done done);
  // Devices were approved or rejected: refresh the anchor table; a new revision if the config changed.
  void DevicesChanged(Done done);

  // Calibration run (issue 13; calibration_plan.h): with a plan, this and every later revision
  // carries ConfigPush.calibration until SetCalibration(nullopt) makes a revision without it.
  // `done` with the plan's timing once the revision is durable; kInvalidArgument (nothing changed)
  // when the plan does not fit the config or its largest push would not split into datagrams
  // (config_parts.h; a push of more than 24 anchors travels in parts). A later
  // revision the plan no longer fits (anchors removed) drops it: calibration_info() turns empty and
  // calibration_problem() says why.
  using PlanDone = std::function<void(Result<CalibrationPlanInfo>)>;
  void SetCalibration(std::optional<CalibrationPlanRequest> plan, PlanDone done);
  const std::optional<CalibrationPlanInfo>& calibration_info() const { return calibration_info_; }
  const std::string& calibration_problem() const { return calibration_problem_; }
  // The current site config (anchors in push order; tests, the calibration run).
  const v1::ConfigPush& site_config() const { return site_config_; }

  // Boards.
  void StartPush(GatewayDevice& dev, const Now& now);
  void OnConfigAck(GatewayDevice& dev, const v1::ConfigAck& ack);
  void OnHeartbeat(GatewayDevice& dev, const v1::Heartbeat& hb, const Now& now);
  void Forget(uint64_t id);  // rejected: no more pushes
  // Retransmissions that are due.
  void Tick(const Now& now);
  // Monotonic time of the next retransmission (INT64_MAX: none).
  int64_t next_due_ns() const;
  void RefreshMetrics();

  // The push a board would get now (tests, diagnostics): revision 0 = none yet.
  struct PushState {
    int64_t pushing_revision = 0;
    RetryBackoff backoff{BackoffOptions{}};
    int64_t refused_revision = 0;
    int64_t reported_revision = 0;  // Heartbeat.config_revision
  };
  const PushState* push_state(uint64_t id) const;

 private:
  struct Candidate {
    v1::ConfigPush config;
    std::string bytes;
    std::string summary;
    TdmaPlan plan;
    SchedulerFrame frame;
    size_t anchors = 0;
    uint32_t tags = 0;
    std::optional<CalibrationPlanInfo> calibration;
    std::string calibration_problem;
  };
  PushState& StateOf(uint64_t id);
  void ApplyAnchorTable();
  void ApplySurvey(SurveySnapshot&& survey);
  const GatewayDevice* AnchorBoard(const AnchorRecord& a) const;
  bool BuildConfig(const SiteSettings& site, Candidate* out) const;  // false: same as the current revision
  void AdoptRevision(int64_t revision, Candidate&& c, const Now& now);
  void RebuildConfig(Done done, std::string reason = "site change");
  void SendPush(GatewayDevice& dev, const PushState& st);
  void EnsurePushes(const Now& now);
  void ConfigureScheduler(const Now& now);

  BackoffOptions backoff_;
  DeviceRegistry& registry_;
  TagTracking& tracking_;
  TagScheduler& scheduler_;
  StoreExecutor& store_;
  const Clock& clock_;

  SiteSettings site_;
  std::vector<AnchorRecord> anchors_;  // survey, by id
  SiteBounds bounds_;                  // BoundsOfSurvey of the survey and the sites
  v1::ConfigPush site_config_;
  SchedulerFrame frame_;
  std::vector<SiteWall> walls_;          // the survey's site's radio layout (the scheduler's SiteRf)
  std::vector<SiteObstacle> obstacles_;
  std::string site_config_bytes_;
  int64_t revision_ = 0;
  std::optional<CalibrationPlanRequest> calibration_;
  std::optional<CalibrationPlanInfo> calibration_info_;
  std::string calibration_problem_;
  std::unordered_map<uint64_t, PushState> push_;
  std::unordered_set<uint64_t> pushing_;
  v1::Downlink downlink_;

  Counter* pushes_sent_ = nullptr;
  Counter* acks_ = nullptr;
  Counter* refused_ = nullptr;
  Gauge* lagging_ = nullptr;
  Gauge* refused_devices_ = nullptr;
  Gauge* revision_metric_ = nullptr;
};


// The bounds of the site most anchors with a site_id belong to (ties: the lowest site id); empty
// when no anchor has a site or that site has no bounds.
SiteBounds BoundsOfSurvey(const std::vector<AnchorRecord>& anchors, const std::vector<SiteRecord>& sites);

// The survey change of an AnchorEdit (GatewayControl::UpsertAnchor): update, or add with x, y, z.
Status ApplyAnchorEdit(Store& store, const AnchorEdit& e);

}  // namespace uwb
