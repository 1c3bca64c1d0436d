#include "daemon/metrics/metrics_registry.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>

namespace uwb {
namespace {

bool ValidMetricName(std::string_view n) {
  if (n.empty()) return false;
  for (size_t i = 0; i < n.size(); ++i) {
    const char c = n[i];
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':';
    const bool digit = c >= '0' && c <= '9';
    if (!(alpha || (i > 0 && digit))) return false;
  }
  return true;
}

bool ValidLabelName(std::string_view n) {
  if (n.empty() || n.substr(0, 2) == "__") return false;
  for (size_t i = 0; i < n.size(); ++i) {
    const char c = n[i];
    const bool alpha = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
    const bool digit = c >= '0' && c <= '9';
    if (!(alpha || (i > 0 && digit))) return false;
  }
  return true;
}

const char* TypeName(MetricType t) {
  switch (t) {
    case MetricType::kCounter: return "counter";
    case MetricType::kGauge: return "gauge";
    case MetricType::kHistogram: return "histogram";
  }
  return "untyped";
}

// `{a="x",b="y"` without the closing brace (so histograms can append `,le=...`); empty when there
// are no labels.
std::string LabelPrefix(const std::vector<std::string>& names, const std::vector<std::string>& values) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) {
    s += i == 0 ? "{" : ",";
    s += names[i];
    s += "=\"";
    s += EscapeLabelValue(values[i]);
    s += '"';
  }
  return s;
}

std::string CloseLabels(const std::string& prefix) { return prefix.empty() ? prefix : prefix + "}"; }

void AppendSample(std::string* out, const std::string& name, const std::string& labels,
                  const std::string& value) {
  *out += name;
  *out += labels;
  *out += ' ';
  *out += value;
  *out += '\n';
}

void RenderChild(std::string* out, const std::string& name, const std::string& prefix, const Counter& c) {
  AppendSample(out, name, CloseLabels(prefix), std::to_string(c.value()));
}

void RenderChild(std::string* out, const std::string& name, const std::string& prefix, const Gauge& g) {
  AppendSample(out, name, CloseLabels(prefix), FormatMetricValue(g.value()));
}

void RenderChild(std::string* out, const std::string& name, const std::string& prefix,
                 const Histogram& h) {
  const std::string open = prefix.empty() ? "{" : prefix + ",";
  uint64_t cumulative = 0;
  const auto& bounds = h.upper_bounds();
  for (size_t i = 0; i <= bounds.size(); ++i) {
    cumulative += h.bucket_count(i);
    const std::string le = i < bounds.size() ? FormatMetricValue(bounds[i]) : "+Inf";
    AppendSample(out, name + "_bucket", open + "le=\"" + le + "\"}", std::to_string(cumulative));
  }
  AppendSample(out, name + "_sum", CloseLabels(prefix), FormatMetricValue(h.sum()));
  AppendSample(out, name + "_count", CloseLabels(prefix), std::to_string(cumulative));
}

class CallbackGaugeFamily final : public MetricFamilyBase {
 public:
  CallbackGaugeFamily(std::string name, std::string help, std::function<double()> fn)
      : MetricFamilyBase(std::move(name), std::move(help), MetricType::kGauge, {}), fn_(std::move(fn)) {}

 protected:
  void RenderSamples(std::string* out) const override {
    AppendSample(out, this->name(), "", FormatMetricValue(fn_()));
  }

 private:
  std::function<double()> fn_;
};

}  // namespace

std::string FormatMetricValue(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  // Integral values print as integers (to_chars' shortest form would give "1.7e+09").
  if (v == std::trunc(v) && std::fabs(v) < 9007199254740992.0) {
    return std::to_string(static_cast<int64_t>(v));
  }
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

std::string EscapeLabelValue(std::string_view v) {
  std::string s;
  s.reserve(v.size());
  for (char c : v) {
    if (c == '\\') s += "\\\\";
    else if (c == '"') s += "\\\"";
    else if (c == '\n') s += "\\n";
    else s += c;
  }
  return s;
}

std::string EscapeHelp(std::string_view v) {
  std::string s;
  s.reserve(v.size());
  for (char c : v) {
    if (c == '\\') s += "\\\\";
    else if (c == '\n') s += "\\n";
    else s += c;
  }
  return s;
}

Histogram::Histogram(std::vector<double> upper_bounds) : bounds_(std::move(upper_bounds)) {
  for (size_t i = 0; i < bounds_.size(); ++i) {
    if (!std::isfinite(bounds_[i]) || (i > 0 && !(bounds_[i] > bounds_[i - 1]))) {
      throw std::invalid_argument("histogram bounds must be finite and strictly increasing");
    }
  }
  buckets_ = std::make_unique<std::atomic<uint64_t>[]>(bounds_.size() + 1);
  for (size_t i = 0; i <= bounds_.size(); ++i) buckets_[i].store(0, std::memory_order_relaxed);
}

void Histogram::Observe(double v) {
  // Bucket i counts bounds_[i-1] < v <= bounds_[i]; NaN lands in +Inf.
  const size_t i = std::isnan(v) ? bounds_.size()
                                 : static_cast<size_t>(std::lower_bound(bounds_.begin(), bounds_.end(), v) -
                                                       bounds_.begin());
  buckets_[i].fetch_add(1, std::memory_order_relaxed);
  sum_.fetch_add(v, std::memory_order_relaxed);
}

MetricFamilyBase::MetricFamilyBase(std::string name, std::string help, MetricType type,
                                   std::vector<std::string> label_names)
    : name_(std::move(name)), help_(std::move(help)), type_(type), label_names_(std::move(label_names)) {
  if (!ValidMetricName(name_)) throw std::invalid_argument("invalid metric name: " + name_);
  for (const auto& l : label_names_) {
    if (!ValidLabelName(l) || (type_ == MetricType::kHistogram && l == "le")) {
      throw std::invalid_argument("invalid label name '" + l + "' for metric " + name_);
    }
  }
  for (size_t i = 0; i < label_names_.size(); ++i) {
    for (size_t j = i + 1; j < label_names_.size(); ++j) {
      if (label_names_[i] == label_names_[j]) {
        throw std::invalid_argument("duplicate label name '" + label_names_[i] + "' for metric " + name_);
      }
    }
  }
}

void MetricFamilyBase::Render(std::string* out) const {
  *out += "# HELP " + name_ + " " + EscapeHelp(help_) + "\n";
  *out += "# TYPE " + name_ + " " + TypeName(type_) + "\n";
  RenderSamples(out);
}

template <typename M>
MetricFamily<M>::MetricFamily(std::string name, std::string help, MetricType type,
                              std::vector<std::string> label_names, Factory factory)
    : MetricFamilyBase(std::move(name), std::move(help), type, std::move(label_names)),
      factory_(std::move(factory)) {
  if (this->label_names().empty()) children_.emplace(std::vector<std::string>{}, factory_());
}

template <typename M>
M& MetricFamily<M>::WithLabels(const std::vector<std::string>& values) {
  if (values.size() != label_names().size()) {
    throw std::invalid_argument("metric " + name() + " expects " + std::to_string(label_names().size()) +
                                " label values, got " + std::to_string(values.size()));
  }
  std::lock_guard lock(mu_);
  auto it = children_.find(values);
  if (it == children_.end()) it = children_.emplace(values, factory_()).first;
  return *it->second;
}

template <typename M>
void MetricFamily<M>::RenderSamples(std::string* out) const {
  std::lock_guard lock(mu_);
  for (const auto& [values, child] : children_) {
    RenderChild(out, name(), LabelPrefix(label_names(), values), *child);
  }
}

template class MetricFamily<Counter>;
template class MetricFamily<Gauge>;
template class MetricFamily<Histogram>;

template <typename F>
F& MetricsRegistry::Insert(std::unique_ptr<F> family) {
  std::lock_guard lock(mu_);
  for (const auto& f : families_) {
    if (f->name() == family->name()) throw std::invalid_argument("duplicate metric name: " + f->name());
  }
  F& ref = *family;
  families_.push_back(std::move(family));
  return ref;
}

CounterFamily& MetricsRegistry::AddCounterFamily(std::string name, std::string help,
                                                 std::vector<std::string> label_names) {
  return Insert(std::make_unique<CounterFamily>(std::move(name), std::move(help), MetricType::kCounter,
                                                std::move(label_names),
                                                [] { return std::make_unique<Counter>(); }));
}

GaugeFamily& MetricsRegistry::AddGaugeFamily(std::string name, std::string help,
                                             std::vector<std::string> label_names) {
  return Insert(std::make_unique<GaugeFamily>(std::move(name), std::move(help), MetricType::kGauge,
                                              std::move(label_names),
                                              [] { return std::make_unique<Gauge>(); }));
}

HistogramFamily& MetricsRegistry::AddHistogramFamily(std::string name, std::string help,
                                                     std::vector<std::string> label_names,
                                                     std::vector<double> upper_bounds) {
  Histogram probe(upper_bounds);  // validates the bounds before anything is registered
  return Insert(std::make_unique<HistogramFamily>(
      std::move(name), std::move(help), MetricType::kHistogram, std::move(label_names),
      [bounds = std::move(upper_bounds)] { return std::make_unique<Histogram>(bounds); }));
}

Counter& MetricsRegistry::AddCounter(std::string name, std::string help) {
  return AddCounterFamily(std::move(name), std::move(help), {}).Get();
}

Gauge& MetricsRegistry::AddGauge(std::string name, std::string help) {
  return AddGaugeFamily(std::move(name), std::move(help), {}).Get();
}

Histogram& MetricsRegistry::AddHistogram(std::string name, std::string help,
                                         std::vector<double> upper_bounds) {
  return AddHistogramFamily(std::move(name), std::move(help), {}, std::move(upper_bounds)).Get();
}

void MetricsRegistry::AddGaugeCallback(std::string name, std::string help, std::function<double()> fn) {
  Insert(std::make_unique<CallbackGaugeFamily>(std::move(name), std::move(help), std::move(fn)));
}

std::string MetricsRegistry::RenderPrometheus() const {
  std::string out;
  std::lock_guard lock(mu_);
  for (const auto& f : families_) f->Render(&out);
  return out;
}

}  // namespace uwb
