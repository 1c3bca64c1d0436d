// MetricsRegistry: counters, gauges and fixed-bucket histograms, with labels, rendered in the
// Prometheus text exposition format (version 0.0.4) for GET /metrics.
//
// Hot path: Counter::Increment, Gauge::Set/Add and Histogram::Observe are lock-free (relaxed atomics)
// and never allocate. Registration and the first WithLabels() of a label combination take a mutex and
// allocate; callers on a hot path look a child up once and keep the reference.
// Ownership: the registry owns every family and child; references stay valid for the registry's
// lifetime (children are never removed).
// Thread-safety: everything is safe to call from any thread. A scrape sees each value atomically but
// not a consistent snapshot across values (as with every Prometheus client).
// Errors: registering a bad name, a duplicate name or a wrong label count is a programming error and
// throws std::invalid_argument (daemon code only; never on the hot path).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

namespace uwb {

class Counter {
 public:
  void Increment(uint64_t n = 1) { value_.fetch_add(n, std::memory_order_relaxed); }
  uint64_t value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<uint64_t> value_{0};
};

class Gauge {
 public:
  void Set(double v) { value_.store(v, std::memory_order_relaxed); }
  void Add(double v) { value_.fetch_add(v, std::memory_order_relaxed); }
  double value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<double> value_{0.0};
};

// Cumulative histogram with fixed upper bounds (`le`), in the unit of the metric name (e.g. seconds).
class Histogram {
 public:
  // `upper_bounds` must be finite and strictly increasing; +Inf is implicit.
  explicit Histogram(std::vector<double> upper_bounds);
  void Observe(double v);

  const std::vector<double>& upper_bounds() const { return bounds_; }
  // Non-cumulative count of bucket i (i == upper_bounds().size() is the +Inf bucket).
  uint64_t bucket_count(size_t i) const { return buckets_[i].load(std::memory_order_relaxed); }
  double sum() const { return sum_.load(std::memory_order_relaxed); }

 private:
  std::vector<double> bounds_;
  std::unique_ptr<std::atomic<uint64_t>[]> buckets_;
  std::atomic<double> sum_{0.0};
};

enum class MetricType : uint8_t { kCounter, kGauge, kHistogram };

class MetricFamilyBase {
 public:
  MetricFamilyBase(std::string name, std::string help, MetricType type,
                   std::vector<std::string> label_names);
  virtual ~MetricFamilyBase() = default;
  MetricFamilyBase(const MetricFamilyBase&) = delete;
  MetricFamilyBase& operator=(const MetricFamilyBase&) = delete;

  const std::string& name() const { return name_; }
  const std::string& help() const { return help_; }
  MetricType type() const { return type_; }
  const std::vector<std::string>& label_names() const { return label_names_; }

  // Appends the # HELP / # TYPE lines and every sample of this family.
  void Render(std::string* out) const;

 protected:
  virtual void RenderSamples(std::string* out) const = 0;

 private:
  std::string name_;
  std::string help_;
  MetricType type_;
  std::vector<std::string> label_names_;
};

// A metric name with one child per combination of label values. A family without labels has exactly
// one child, returned by Get().
template <typename M>
class MetricFamily final : public MetricFamilyBase {
 public:
  using Factory = std::function<std::unique_ptr<M>()>;
  MetricFamily(std::string name, std::string help, MetricType type,
               std::vector<std::string> label_names, Factory factory);

  // The child for these label values (one per label name, in order); created on first use.
  // Throws std::invalid_argument on a wrong number of values.
  M& WithLabels(const std::vector<std::string>& values);
  // The child of a family without labels.
  M& Get() { return WithLabels({}); }

 protected:
  void RenderSamples(std::string* out) const override;

 private:
  Factory factory_;
  mutable std::mutex mu_;
  std::map<std::vector<std::string>, std::unique_ptr<M>> children_;  // sorted: stable output
};

using CounterFamily = MetricFamily<Counter>;
using GaugeFamily = MetricFamily<Gauge>;
using HistogramFamily = MetricFamily<Histogram>;

class MetricsRegistry {
 public:
  MetricsRegistry() = default;
  MetricsRegistry(const MetricsRegistry&) = delete;
  MetricsRegistry& operator=(const MetricsRegistry&) = delete;

  // Names follow Prometheus rules: [a-zA-Z_:][a-zA-Z0-9_:]*; counters end in `_total`
  // (recommended, not enforced). Label names: [a-zA-Z_][a-zA-Z0-9_]*, not starting with "__",
  // not "le" for histograms.
  CounterFamily& AddCounterFamily(std::string name, std::string help,
                                  std::vector<std::string> label_names);
  GaugeFamily& AddGaugeFamily(std::string name, std::string help,
                              std::vector<std::string> label_names);
  HistogramFamily& AddHistogramFamily(std::string name, std::string help,
                                      std::vector<std::string> label_names,
                                      std::vector<double> upper_bounds);

  // Shorthands for families without labels.
  Counter& AddCounter(std::string name, std::string help);
  Gauge& AddGauge(std::string name, std::string help);
  Histogram& AddHistogram(std::string name, std::string help, std::vector<double> upper_bounds);
  // A gauge whose value `fn` computes at every scrape (on the scraping thread; must be cheap and
  // thread-safe). `fn` must stay callable for the registry's lifetime.
  void AddGaugeCallback(std::string name, std::string help, std::function<double()> fn);

  // The whole registry in registration order, text format 0.0.4.
  std::string RenderPrometheus() const;

  // Content-Type of RenderPrometheus() output.
  static constexpr std::string_view kContentType = "text/plain; version=0.0.4; charset=utf-8";

 private:
  template <typename F>
  F& Insert(std::unique_ptr<F> family);

  mutable std::mutex mu_;
  std::vector<std::unique_ptr<MetricFamilyBase>> families_;
};

// Formatting helpers of the text format (exposed for tests and for custom collectors).
// A sample value: shortest round-trip decimal, "+Inf", "-Inf" or "NaN".
std::string FormatMetricValue(double v);
// Label value escaping: backslash, double quote and line feed.
std::string EscapeLabelValue(std::string_view v);
// HELP text escaping: backslash and line feed.
std::string EscapeHelp(std::string_view v);

}  // namespace uwb
