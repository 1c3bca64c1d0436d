#include "daemon/estimation/window/window_estimator.h"

namespace uwb {
namespace {

template <typename F>
auto Visit(std::variant<WindowEstimator<2>, WindowEstimator<3>>& v, F&& f) {
  return v.index() == 0 ? f(std::get<0>(v)) : f(std::get<1>(v));
}
template <typename F>
auto Visit(const std::variant<WindowEstimator<2>, WindowEstimator<3>>& v, F&& f) {
  return v.index() == 0 ? f(std::get<0>(v)) : f(std::get<1>(v));
}

}  // namespace

WindowTracker::WindowTracker(const AnchorTable* anchors, const FilterSettings& settings, const WindowSettings& window)
    : settings_(settings.Validate().ok() ? settings : FilterSettings{}),
      window_(window.Validate().ok() ? window : WindowSettings{}),
      e_(std::in_place_index<1>, anchors, settings, window) {
  if (settings_.mode == FilterMode::kFixedHeight) e_.emplace<0>(anchors, settings, window);
}

Status WindowTracker::Configure(const FilterSettings& settings, const WindowSettings& window) {
  if (const Status st = settings.Validate(); !st.ok()) return st;
  if (const Status st = window.Validate(); !st.ok()) return st;
  const bool two_d = settings.mode == FilterMode::kFixedHeight;
  if (two_d != (e_.index() == 0)) {
    const AnchorTable* anchors = Visit(e_, [](auto& e) { return e.anchors(); });
    const SiteBounds bounds = Visit(e_, [](auto& e) { return e.bounds(); });
    if (two_d) {
      e_.emplace<0>(anchors, settings, window);
    } else {
      e_.emplace<1>(anchors, settings, window);
    }
    if (!bounds.empty()) Visit(e_, [&](auto& e) { return e.SetBounds(bounds); }).IgnoreError();  // validated before
  } else if (const Status st = Visit(e_, [&](auto& e) { return e.Configure(settings, window); }); !st.ok()) {
    return st;
  }
  settings_ = settings;
  window_ = window;
  return Status();
}

Status WindowTracker::SetBounds(const SiteBounds& bounds) {
  return Visit(e_, [&](auto& e) { return e.SetBounds(bounds); });
}
size_t WindowTracker::UpdateBatch(const RangeObservation* obs, size_t n, MeasurementStatus* statuses) {
  return Visit(e_, [&](auto& e) { return e.UpdateBatch(obs, n, statuses); });
}
MeasurementStatus WindowTracker::Update(const RangeObservation& obs) {
  return Visit(e_, [&](auto& e) { return e.Update(obs); });
}
bool WindowTracker::has_fix() const {
  return Visit(e_, [](const auto& e) { return e.has_fix(); });
}
TrackState WindowTracker::state() const {
  return Visit(e_, [](const auto& e) { return e.state(); });
}
TrackState WindowTracker::PredictTo(int64_t t_ns) const {
  return Visit(e_, [&](const auto& e) { return e.PredictTo(t_ns); });
}
const TrackerCounters& WindowTracker::counters() const {
  return e_.index() == 0 ? std::get<0>(e_).counters() : std::get<1>(e_).counters();
}
const WindowCounters& WindowTracker::window_counters() const {
  return e_.index() == 0 ? std::get<0>(e_).window_counters() : std::get<1>(e_).window_counters();
}
double WindowTracker::sigma_m() const {
  return Visit(e_, [](const auto& e) { return e.sigma_m(); });
}
void WindowTracker::SetSmoothSink(WindowEstimator<3>::SmoothSink sink, void* context) {
  Visit(e_, [&](auto& e) {
    e.SetSmoothSink(sink, context);
    return 0;
  });
}
void WindowTracker::FlushSmoothed() {
  Visit(e_, [](auto& e) {
    e.FlushSmoothed();
    return 0;
  });
}
void WindowTracker::Reset() {
  Visit(e_, [](auto& e) {
    e.Reset();
    return 0;
  });
}

}  // namespace uwb
