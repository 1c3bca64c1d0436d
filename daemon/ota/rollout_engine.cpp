#include "daemon/ota/rollout_engine.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <set>

#include "daemon/store/store.h"

namespace uwb {
namespace {

using BS = BoardOtaState;

std::string Hex(uint64_t id) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(id));
  return buf;
}

bool Active(BS s) { return s == BS::kOffered || s == BS::kDownloading || s == BS::kReady || s == BS::kApplying || s == BS::kTrial; }
bool Downloading(BS s) { return s == BS::kOffered || s == BS::kDownloading; }
bool Down(BS s) { return s == BS::kApplying || s == BS::kTrial; }
bool Failed(BS s) { return s == BS::kFailed || s == BS::kRolledBack; }

std::string ErrorText(const v1::OtaStatus& st) {
  if (st.error() == v1::OTA_ERROR_NONE) return st.error_detail().empty() ? "the board gave no reason" : st.error_detail();
  std::string e = v1::OtaError_Name(st.error());
  if (e.rfind("OTA_ERROR_", 0) == 0) e = e.substr(10);
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (!st.error_detail().empty()) e += ": " + st.error_detail();
  return e;
}

std::string Seconds(int64_t ms) { return std::to_string(ms / 1000) + " s"; }

// "2026-12-22T10:00:00.000Z"
std::string UtcText(int64_t wall_ms) {
  const std::time_t s = static_cast<std::time_t>(wall_ms / 1000);
  std::tm tm{};
  gmtime_r(&s, &tm);
  char buf[40];
  const size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(wall_ms % 1000));
  return buf;
}

}  // namespace

std::vector<WaveProgress> WavesOf(const StoredRollout& r) {
  std::vector<WaveProgress> out(std::max<uint32_t>(1, r.rollout.wave_count));
  for (uint32_t i = 0; i < out.size(); ++i) out[i].wave = i;
  for (const RolloutBoardRecord& b : r.boards) {
    if (b.wave >= out.size()) continue;
    WaveProgress& w = out[b.wave];
    ++w.boards;
    if (b.state == BS::kQueued) ++w.queued;
    else if (b.state == BS::kSucceeded) ++w.succeeded;
    else if (Failed(b.state)) ++w.failed;
    else if (b.state == BS::kSkipped) ++w.skipped;
    else ++w.in_progress;
  }
  for (WaveProgress& w : out) {
    w.started = w.wave < r.rollout.current_wave ||
                (w.wave == r.rollout.current_wave && r.rollout.state != RolloutState::kPending);
    w.finished = w.queued == 0 && w.in_progress == 0 && w.started;
  }
  return out;
}

Result<std::unique_ptr<RolloutEngine>> RolloutEngine::Open(RolloutEngineDeps deps) {
  if (deps.store == nullptr || deps.control == nullptr || deps.clock == nullptr || !deps.fleet || !deps.image) {
    return Status(StatusCode::kInvalidArgument, "rollout engine: store, control, clock, fleet and image are required");
  }
  Result<std::vector<StoredRollout>> stored = deps.store->ListRollouts();
  if (!stored.ok()) return stored.status();
  std::unique_ptr<RolloutEngine> e(new RolloutEngine(std::move(deps)));
  const int64_t t = e->now().mono_ns;
  size_t resumed = 0;
  for (StoredRollout& s : *stored) {
    Live& l = e->rollouts_[s.rollout.id];
    l.s = std::move(s);
    l.timers.assign(l.s.boards.size(), Timers{t, t, 0, false});
  }
  e->RefreshSilentAnchors();
  for (auto& [id, l] : e->rollouts_) {
    Batch b;
    for (size_t i = 0; i < l.s.boards.size(); ++i) {
      if (Downloading(l.s.boards[i].state)) {
        const uint64_t dev = l.s.boards[i].device_id;
        const uint32_t image = l.s.rollout.image_id;
        b.commands.push_back([c = e->d_.control, dev, image] { c->Offer(dev, image); });
      }
    }
    if (!RolloutFinished(l.s.rollout.state)) {
      ++resumed;
      spdlog::info("rollout {}: reloaded {} (wave {}/{}), image {} {}", id, RolloutStateName(l.s.rollout.state),
                   l.s.rollout.current_wave + 1, l.s.rollout.wave_count, l.s.rollout.image_id, l.s.rollout.image_version);
    }
    e->Advance(l, b);
    e->Commit(l, b);
  }
  if (resumed > 0) spdlog::info("rollouts: {} unfinished rollout(s) continue after restart", resumed);
  return e;
}

void RolloutEngine::SetBoard(Live& l, size_t i, BoardOtaState s, std::string reason, Batch& b) {
  RolloutBoardRecord& r = l.s.boards[i];
  if (r.state == s && r.reason == reason) return;
  const Now n = now();
  const BS from = r.state;
  r.state = s;
  r.reason = std::move(reason);
  r.updated_at_ms = n.wall_ms();
  if (s == BS::kOffered) l.timers[i].offered_ns = n.mono_ns;
  if (s == BS::kApplying) l.timers[i].applied_ns = n.mono_ns;
  b.boards.push_back(i);
  RolloutEventRecord e;
  e.rollout_id = l.s.rollout.id;
  e.device_id = r.device_id;
  e.at_ms = n.wall_ms();
  e.state = BoardOtaStateName(s);
  e.detail = std::string("from ") + BoardOtaStateName(from) + (r.reason.empty() ? "" : ": " + r.reason);
  if (Failed(s)) {
    spdlog::warn("rollout {}: board {} {} -> {} ({})", e.rollout_id, Hex(r.device_id), BoardOtaStateName(from), e.state, r.reason);
  } else {
    spdlog::info("rollout {}: board {} {} -> {}{}", e.rollout_id, Hex(r.device_id), BoardOtaStateName(from), e.state,
                 r.reason.empty() ? "" : " (" + r.reason + ")");
  }
  b.events.push_back(std::move(e));
}

void RolloutEngine::SetRollout(Live& l, RolloutState s, std::string reason, Batch& b) {
  RolloutRecord& r = l.s.rollout;
  const Now n = now();
  const RolloutState from = r.state;
  r.state = s;
  r.reason = std::move(reason);
  r.updated_at_ms = n.wall_ms();
  b.rollout_changed = true;
  RolloutEventRecord e;
  e.rollout_id = r.id;
  e.at_ms = n.wall_ms();
  e.state = RolloutStateName(s);
  e.detail = std::string("from ") + RolloutStateName(from) + ", wave " + std::to_string(r.current_wave + 1) + "/" +
             std::to_string(r.wave_count) + (r.reason.empty() ? "" : ": " + r.reason);
  spdlog::log(s == RolloutState::kHalted ? spdlog::level::warn : spdlog::level::info, "rollout {}: {} -> {} ({})", r.id,
              RolloutStateName(from), e.state, e.detail);
  b.events.push_back(std::move(e));
}

void RolloutEngine::Commit(Live& l, Batch& b) {
  if (b.rollout_changed || !b.boards.empty() || !b.events.empty()) {
    std::vector<RolloutBoardRecord> boards;
    std::vector<bool> seen(l.s.boards.size(), false);
    for (size_t i : b.boards) {
      if (seen[i]) continue;
      seen[i] = true;
      boards.push_back(l.s.boards[i]);
    }
    const Status st = d_.store->RecordRolloutChange(b.rollout_changed ? &l.s.rollout : nullptr, boards, l.s.rollout.id, b.events);
    if (!st.ok()) spdlog::error("rollout {}: storing {} change(s) failed: {}", l.s.rollout.id, b.events.size(), st.ToString());
    if (d_.on_event) {
      for (const RolloutEventRecord& e : b.events) d_.on_event(e);
    }
  }
  for (auto& c : b.commands) c();
  b = Batch{};
}

bool RolloutEngine::CanApply(const Live& l, size_t i) const {
  const RolloutBoardRecord& me = l.s.boards[i];
  if (!me.anchor) return true;
  std::set<uint64_t> down;
  for (const auto& [id, other] : rollouts_) {
    for (const RolloutBoardRecord& o : other.s.boards) {
      if (o.anchor && o.site_id == me.site_id && Down(o.state)) down.insert(o.device_id);
    }
  }
  for (const auto& [dev, site] : silent_anchors_) {
    if (site == me.site_id && dev != me.device_id) down.insert(dev);
  }
  return down.size() < l.s.rollout.max_anchors_down;
}

void RolloutEngine::RefreshSilentAnchors() {
  const bool any = std::any_of(rollouts_.begin(), rollouts_.end(),
                               [](const auto& r) { return !RolloutFinished(r.second.s.rollout.state); });
  if (!any) {
    silent_anchors_.clear();
    return;
  }
  Result<std::vector<FleetBoard>> fleet = d_.fleet();
  if (!fleet.ok()) {
    spdlog::warn("rollouts: the fleet could not be read ({}); anchors down are the rollouts' own only",
                 fleet.status().ToString());
    silent_anchors_.clear();
    return;
  }
  const int64_t now_ms = now().wall_ms();
  std::map<uint64_t, int64_t> silent;
  for (const FleetBoard& f : *fleet) {
    if (f.role != "anchor") continue;
    if (f.last_seen_ms == 0 || now_ms - f.last_seen_ms > d_.anchor_silent_ms) silent[f.device_id] = f.site_id;
  }
  for (const auto& [dev, site] : silent) {
    if (!silent_anchors_.count(dev)) spdlog::info("rollouts: anchor {} of site {} is silent: it counts as down", Hex(dev), site);
  }
  silent_anchors_ = std::move(silent);
}

void RolloutEngine::Offer(Live& l, size_t i, Batch& b) {
  const uint64_t dev = l.s.boards[i].device_id;
  const uint32_t image = l.s.rollout.image_id;
  l.timers[i].offered_ns = now().mono_ns;
  b.commands.push_back([c = d_.control, dev, image] { c->Offer(dev, image); });
}

bool ApplyTimeNear(const RolloutRecord& r, int64_t now_wall_ms) {
  return r.apply_not_before_ms == 0 || r.apply_not_before_ms - now_wall_ms <= kApplyLeadMs;
}

uint32_t ApplyDelayMs(const RolloutRecord& r, int64_t now_wall_ms) {
  if (r.apply_not_before_ms == 0) return r.apply_delay_ms;
  return static_cast<uint32_t>(std::clamp<int64_t>(r.apply_not_before_ms - now_wall_ms, 0, kApplyLeadMs));
}

void RolloutEngine::SendApply(Live& l, size_t i, Batch& b) {
  const Now n = now();
  const uint32_t delay = ApplyDelayMs(l.s.rollout, n.wall_ms());
  l.timers[i].apply_sent = true;
  l.timers[i].apply_delay_ns = int64_t{delay} * 1'000'000;  // the apply timeout counts from the reboot
  const uint64_t dev = l.s.boards[i].device_id;
  if (l.s.rollout.apply_not_before_ms != 0) {
    spdlog::info("rollout {}: board {} reboots into {} in {} ms (at {})", l.s.rollout.id, Hex(dev),
                 l.s.rollout.image_version, delay, UtcText(l.s.rollout.apply_not_before_ms));
  }
  b.commands.push_back([c = d_.control, dev, delay] { c->Apply(dev, delay); });
}

void RolloutEngine::AbortAgain(Live& l, size_t i, Batch& b) {
  const uint64_t dev = l.s.boards[i].device_id;
  spdlog::info("rollout {}: board {} is on trial after the abort: OTA_ABORT again", l.s.rollout.id, Hex(dev));
  b.commands.push_back([c = d_.control, dev] { c->Abort(dev); });
}

void RolloutEngine::Halt(Live& l, std::string reason, Batch& b) {
  const int64_t t = now().mono_ns;
  for (size_t i = 0; i < l.s.boards.size(); ++i) {
    const BS s = l.s.boards[i].state;
    const Timers& tm = l.timers[i];
    const bool reboot_ahead = s == BS::kApplying && tm.apply_sent && t < tm.applied_ns + tm.apply_delay_ns;
    if (Downloading(s) || s == BS::kReady || reboot_ahead) {
      const uint64_t dev = l.s.boards[i].device_id;
      b.commands.push_back([c = d_.control, dev] { c->Abort(dev); });
      SetBoard(l, i, BS::kQueued,
               reboot_ahead ? "rollout halted before this board rebooted" : "rollout halted before this board was applied", b);
    }
  }
  SetRollout(l, RolloutState::kHalted, std::move(reason), b);
}

void RolloutEngine::Advance(Live& l, Batch& b) {
  CheckTimeouts(l, b);
  RolloutRecord& r = l.s.rollout;
  while (r.state == RolloutState::kRunning) {
    const uint32_t w = r.current_wave;
    for (size_t i = 0; i < l.s.boards.size(); ++i) {
      RolloutBoardRecord& x = l.s.boards[i];
      if (x.wave != w || x.state != BS::kQueued) continue;
      auto v = versions_.find(x.device_id);
      if (v != versions_.end() && v->second == r.image_version) {
        SetBoard(l, i, BS::kSkipped, "already on " + r.image_version, b);
        continue;
      }
      SetBoard(l, i, BS::kOffered, "", b);
      Offer(l, i, b);
    }
    const bool apply_time = ApplyTimeNear(r, now().wall_ms());
    for (size_t i = 0; i < l.s.boards.size(); ++i) {
      RolloutBoardRecord& x = l.s.boards[i];
      if (x.wave != w || x.state != BS::kReady || !apply_time || !CanApply(l, i)) continue;
      SetBoard(l, i, BS::kApplying, "", b);
      SendApply(l, i, b);
    }
    uint32_t total = 0, failed = 0, open = 0;
    for (const RolloutBoardRecord& x : l.s.boards) {
      if (x.wave != w || x.state == BS::kSkipped) continue;
      ++total;
      if (Failed(x.state)) ++failed;
      if (!BoardOtaFinished(x.state)) ++open;
    }
    if (total > 0 && static_cast<double>(failed) > r.max_failure_ratio * static_cast<double>(total)) {
      Halt(l,
           "wave " + std::to_string(w + 1) + ": " + std::to_string(failed) + " of " + std::to_string(total) +
               " board(s) failed, above the maximum failure ratio " + std::to_string(r.max_failure_ratio).substr(0, 4),
           b);
      return;
    }
    if (open > 0) return;
    if (w + 1 >= r.wave_count) {
      SetRollout(l, RolloutState::kCompleted, "", b);
      return;
    }
    r.current_wave = w + 1;
    b.rollout_changed = true;
    RolloutEventRecord e;
    e.rollout_id = r.id;
    e.at_ms = now().wall_ms();
    e.state = "running";
    e.detail = "wave " + std::to_string(w + 2) + "/" + std::to_string(r.wave_count) + " started (wave " +
               std::to_string(w + 1) + ": " + std::to_string(failed) + " of " + std::to_string(total) + " failed)";
    spdlog::info("rollout {}: {}", r.id, e.detail);
    b.events.push_back(std::move(e));
  }
}

void RolloutEngine::CheckTimeouts(Live& l, Batch& b) {
  const int64_t t = now().mono_ns;
  const RolloutRecord& r = l.s.rollout;
  for (size_t i = 0; i < l.s.boards.size(); ++i) {
    const BS s = l.s.boards[i].state;
    Timers& tm = l.timers[i];
    // An offer or OTA_APPLY the board has not answered may have been lost: send it again.
    if ((s == BS::kOffered || (s == BS::kApplying && tm.apply_sent)) && r.state != RolloutState::kAborted &&
        t - std::max(tm.resent_ns, s == BS::kOffered ? tm.offered_ns : tm.applied_ns) > kResendNs) {
      tm.resent_ns = t;  // not offered_ns / applied_ns: the timeouts still count from the first
      const uint64_t dev = l.s.boards[i].device_id;
      if (s == BS::kOffered) {
        b.commands.push_back([c = d_.control, dev, image = r.image_id] { c->Offer(dev, image); });
      } else {
        // The time left to the apply time, as the first one (not apply_delay_ms: 0 with --apply-at).
        b.commands.push_back([c = d_.control, dev, delay = ApplyDelayMs(r, now().wall_ms())] { c->Apply(dev, delay); });
      }
    }
    std::string why;
    if (Downloading(s) && t - l.timers[i].offered_ns > r.download_timeout_ms * 1'000'000) {
      why = "timeout: no verified image " + Seconds(r.download_timeout_ms) + " after the offer";
    } else if (Down(s) && t - (l.timers[i].applied_ns + l.timers[i].apply_delay_ns) > r.apply_timeout_ms * 1'000'000) {
      why = "timeout: not confirmed " + Seconds(r.apply_timeout_ms) + " after the apply";
    }
    if (why.empty()) continue;
    const uint64_t dev = l.s.boards[i].device_id;
    b.commands.push_back([c = d_.control, dev] { c->Abort(dev); });
    SetBoard(l, i, BS::kFailed, std::move(why), b);
  }
}

Result<StoredRollout> RolloutEngine::Create(const RolloutRequest& q) {
  const std::optional<ImageInfo> image = d_.image(q.image_id);
  if (!image) return Status(StatusCode::kNotFound, "image_id: no firmware image " + std::to_string(q.image_id));
  Result<std::vector<FleetBoard>> fleet = d_.fleet();
  if (!fleet.ok()) return fleet.status();
  for (FleetBoard& f : *fleet) {
    auto v = versions_.find(f.device_id);
    if (v != versions_.end() && !v->second.empty()) f.firmware_version = v->second;
  }
  Result<RolloutPlan> plan = PlanRollout(q, *image, *fleet);
  if (!plan.ok()) return plan.status();
  // A board belongs to at most one rollout that may still touch it: one where it is offered ..
  // trial, or queued in a rollout that is not finished.
  for (const RolloutBoardRecord& nb : plan->boards) {
    if (nb.state == BS::kSkipped) continue;
    for (const auto& [id, other] : rollouts_) {
      for (const RolloutBoardRecord& ob : other.s.boards) {
        if (ob.device_id != nb.device_id) continue;
        const bool busy = Active(ob.state) || (ob.state == BS::kQueued && !RolloutFinished(other.s.rollout.state));
        if (!busy) continue;
        return Status(StatusCode::kFailedPrecondition, "board " + Hex(nb.device_id) + " is " + BoardOtaStateName(ob.state) +
                                                           " in rollout " + std::to_string(id));
      }
    }
  }
  const Now n = now();
  plan->rollout.created_at_ms = plan->rollout.updated_at_ms = n.wall_ms();
  for (RolloutBoardRecord& rb : plan->boards) rb.updated_at_ms = n.wall_ms();
  RolloutEventRecord e;
  e.at_ms = n.wall_ms();
  e.state = RolloutStateName(plan->rollout.state);
  e.detail = "created by " + q.who + ": image " + std::to_string(image->image_id) + " " + image->version + ", " +
             std::to_string(plan->boards.size()) + " board(s) in " + std::to_string(plan->rollout.wave_count) +
             " wave(s) (" + WavesText(plan->rollout.waves) + ")" + (plan->note.empty() ? "" : "; " + plan->note);
  Result<RolloutRecord> stored = d_.store->CreateRollout(plan->rollout, plan->boards, e);
  if (!stored.ok()) return stored.status();
  e.rollout_id = stored->id;
  spdlog::info("rollout {}: {}", e.rollout_id, e.detail);
  Live& l = rollouts_[stored->id];
  l.s.rollout = *stored;
  l.s.boards = std::move(plan->boards);
  l.timers.assign(l.s.boards.size(), Timers{n.mono_ns, n.mono_ns, 0, false});
  if (d_.on_event) d_.on_event(e);
  RefreshSilentAnchors();
  Batch b;
  Advance(l, b);
  Commit(l, b);
  return l.s;
}

Result<StoredRollout> RolloutEngine::Get(uint32_t id) const {
  auto it = rollouts_.find(id);
  if (it == rollouts_.end()) return Status(StatusCode::kNotFound, "no rollout " + std::to_string(id));
  return it->second.s;
}

std::vector<StoredRollout> RolloutEngine::List() const {
  std::vector<StoredRollout> out;
  for (const auto& [id, l] : rollouts_) out.push_back(l.s);
  return out;
}

Result<StoredRollout> RolloutEngine::Pause(uint32_t id, const std::string& who) {
  auto it = rollouts_.find(id);
  if (it == rollouts_.end()) return Status(StatusCode::kNotFound, "no rollout " + std::to_string(id));
  Live& l = it->second;
  if (l.s.rollout.state == RolloutState::kPaused) return l.s;
  if (l.s.rollout.state != RolloutState::kRunning && l.s.rollout.state != RolloutState::kPending) {
    return Status(StatusCode::kFailedPrecondition,
                  "rollout " + std::to_string(id) + " is " + RolloutStateName(l.s.rollout.state) + ", cannot pause");
  }
  Batch b;
  SetRollout(l, RolloutState::kPaused, "paused by " + who, b);
  Commit(l, b);
  return l.s;
}

Result<StoredRollout> RolloutEngine::Resume(uint32_t id, const std::string& who) {
  auto it = rollouts_.find(id);
  if (it == rollouts_.end()) return Status(StatusCode::kNotFound, "no rollout " + std::to_string(id));
  Live& l = it->second;
  if (l.s.rollout.state == RolloutState::kRunning) return l.s;
  if (l.s.rollout.state != RolloutState::kPaused && l.s.rollout.state != RolloutState::kPending) {
    return Status(StatusCode::kFailedPrecondition,
                  "rollout " + std::to_string(id) + " is " + RolloutStateName(l.s.rollout.state) + ", cannot resume");
  }
  Batch b;
  SetRollout(l, RolloutState::kRunning, "resumed by " + who, b);
  RefreshSilentAnchors();
  Advance(l, b);
  Commit(l, b);
  return l.s;
}

Result<StoredRollout> RolloutEngine::Abort(uint32_t id, const std::string& who) {
  auto it = rollouts_.find(id);
  if (it == rollouts_.end()) return Status(StatusCode::kNotFound, "no rollout " + std::to_string(id));
  Live& l = it->second;
  if (l.s.rollout.state == RolloutState::kAborted || l.s.rollout.state == RolloutState::kCompleted) {
    return Status(StatusCode::kFailedPrecondition,
                  "rollout " + std::to_string(id) + " is " + RolloutStateName(l.s.rollout.state) + ", cannot abort");
  }
  Batch b;
  for (size_t i = 0; i < l.s.boards.size(); ++i) {
    const BS s = l.s.boards[i].state;
    if (!Active(s)) continue;
    const uint64_t dev = l.s.boards[i].device_id;
    b.commands.push_back([c = d_.control, dev] { c->Abort(dev); });
    if (!Down(s)) SetBoard(l, i, BS::kFailed, "aborted by " + who + " before the apply", b);
  }
  SetRollout(l, RolloutState::kAborted, "aborted by " + who, b);
  Commit(l, b);
  return l.s;
}

bool RolloutEngine::ImageInUse(uint32_t image_id) const {
  for (const auto& [id, l] : rollouts_) {
    if (l.s.rollout.image_id != image_id) continue;
    if (!RolloutFinished(l.s.rollout.state)) return true;
    for (const RolloutBoardRecord& x : l.s.boards) {
      if (Downloading(x.state)) return true;
    }
  }
  return false;
}

std::optional<std::pair<RolloutEngine::Live*, size_t>> RolloutEngine::Find(uint64_t device_id) {
  for (auto it = rollouts_.rbegin(); it != rollouts_.rend(); ++it) {
    Live& l = it->second;
    for (size_t i = 0; i < l.s.boards.size(); ++i) {
      if (l.s.boards[i].device_id == device_id && Active(l.s.boards[i].state)) return std::make_pair(&l, i);
    }
  }
  return std::nullopt;
}

void RolloutEngine::OnOtaStatus(uint64_t device_id, const v1::OtaStatus& st) {
  if (!st.running_version().empty()) versions_[device_id] = st.running_version();
  if (Heard(device_id)) AdvanceAll();  // an anchor back: its site may have a slot free
  auto found = Find(device_id);
  if (!found) return;
  Live& l = *found->first;
  const size_t i = found->second;
  if (st.image_id() != 0 && st.image_id() != l.s.rollout.image_id) return;  // about another image
  RolloutBoardRecord& x = l.s.boards[i];
  const bool aborted = l.s.rollout.state == RolloutState::kAborted;
  Batch b;
  switch (st.state()) {
    case v1::OTA_STATE_IDLE:
      if (Downloading(x.state) && !aborted) {
        Offer(l, i, b);  // the board lost the offer (reset): offer again, it resumes by image id
      } else if (Down(x.state) && st.running_version() != l.s.rollout.image_version) {
        SetBoard(l, i, BS::kRolledBack, aborted ? "aborted: back on " + st.running_version() : "back on " + st.running_version() + " without a report", b);
      }
      break;
    case v1::OTA_STATE_DOWNLOADING:
    case v1::OTA_STATE_VERIFYING:
      x.bytes_received = st.bytes_received();
      if (Downloading(x.state)) SetBoard(l, i, BS::kDownloading, "", b);
      break;
    case v1::OTA_STATE_READY:
      x.bytes_received = st.bytes_received();
      if (Downloading(x.state)) {
        const int64_t at = l.s.rollout.apply_not_before_ms;
        SetBoard(l, i, BS::kReady, at > now().wall_ms() ? "waits for the apply time " + UtcText(at) : "", b);
      } else if (x.state == BS::kApplying && !l.timers[i].apply_sent && !aborted) {
        SendApply(l, i, b);  // the apply of an engine before a restart: send it again (same reboot time)
      }
      break;
    case v1::OTA_STATE_TRIAL:
      if (x.state == BS::kApplying || x.state == BS::kReady) SetBoard(l, i, BS::kTrial, "", b);
      if (aborted) AbortAgain(l, i, b);  // the abort was lost (sent while the board rebooted)
      break;
    case v1::OTA_STATE_APPLIED:
      SetBoard(l, i, BS::kSucceeded, "", b);
      break;
    case v1::OTA_STATE_FAILED:
      if (st.error() == v1::OTA_ERROR_DOWNLOAD && Downloading(x.state) && !aborted) {
        // The transfer stalled (the board keeps what it has): offer again, it resumes; the
        // rollout's download timeout still bounds the board.
        x.bytes_received = st.bytes_received();
        Offer(l, i, b);
        break;
      }
      SetBoard(l, i, BS::kFailed, ErrorText(st), b);
      break;
    case v1::OTA_STATE_ROLLED_BACK:
      SetBoard(l, i, BS::kRolledBack, ErrorText(st), b);
      break;
    default:
      break;
  }
  Advance(l, b);
  Commit(l, b);
}

void RolloutEngine::OnBoardOnline(uint64_t device_id, const std::string& firmware_version) {
  if (!firmware_version.empty()) versions_[device_id] = firmware_version;
  if (Heard(device_id)) AdvanceAll();  // an anchor back: its site may have a slot free
  auto found = Find(device_id);
  if (!found) return;
  Live& l = *found->first;
  const size_t i = found->second;
  const RolloutBoardRecord& x = l.s.boards[i];
  Batch b;
  if (Downloading(x.state) && l.s.rollout.state != RolloutState::kAborted) {
    Offer(l, i, b);  // a new session: offer again, the board resumes the same image id
  } else if (Down(x.state) && firmware_version == l.s.rollout.image_version) {
    if (x.state == BS::kApplying) SetBoard(l, i, BS::kTrial, "booted " + firmware_version, b);
    if (l.s.rollout.state == RolloutState::kAborted) AbortAgain(l, i, b);  // booted the trial after the abort
  }
  Advance(l, b);
  Commit(l, b);
}

void RolloutEngine::Tick() {
  RefreshSilentAnchors();
  AdvanceAll();
}

void RolloutEngine::AdvanceAll() {
  for (auto& [id, l] : rollouts_) {
    Batch b;
    Advance(l, b);
    Commit(l, b);
  }
}

bool RolloutEngine::Heard(uint64_t device_id) { return silent_anchors_.erase(device_id) > 0; }

}  // namespace uwb
