#include "firmware/sim/medium.h"

#include <algorithm>
#include <cmath>

#include "core/common/scalar.h"
#include "core/ranging/range_bias.h"
#include "firmware/sim/sim_radio.h"

namespace uwb::sim {

Medium::Medium(EventQueue& queue, const ChannelParams& channel, std::vector<Wall> walls,
               std::vector<Box> boxes, uint64_t seed)
    : queue_(queue),
      propagation_(channel, std::move(walls), std::move(boxes), Mix64(seed ^ 0x57A11ull)),
      rng_(Mix64(seed)) {}

void Medium::Attach(SimRadio* radio) { radios_.push_back(radio); }

void Medium::Detach(SimRadio* radio) {
  radios_.erase(std::remove(radios_.begin(), radios_.end(), radio), radios_.end());
}

void Medium::Launch(const std::shared_ptr<AirFrame>& frame, const SimRadio* sender) {
  ++counters_.frames_sent;
  const ChannelParams& p = propagation_.params();
  std::normal_distribution<double> unit(0.0, 1.0);
  const int64_t shr_ps = frame->rmarker_ps - frame->start_ps;
  const int64_t tail_ps = frame->end_ps - frame->rmarker_ps;
  for (SimRadio* r : radios_) {
    if (r == sender) continue;
    const Eigen::Vector3d rx_pos = r->PositionAt(frame->rmarker_ps);
    const Link link =
        propagation_.Evaluate(frame->position, rx_pos, frame->sender_id, r->id(), frame->phy.channel);
    const double fade = p.fading_db * unit(rng_);
    const double rx_dbm = link.rx_dbm + fade;
    const double ts_noise_m = p.range_noise_m * std::sqrt(2.0) * unit(rng_);
    const double diag_rx = p.diag_noise_db * unit(rng_);
    const double diag_fp = p.diag_noise_db * unit(rng_);
    if (rx_dbm < p.interference_floor_dbm) continue;  // neither heard nor disturbing

    auto a = std::make_shared<Arrival>();
    a->frame = frame;
    a->link = link;
    a->rx_dbm = rx_dbm;
    a->fp_dbm = link.fp_dbm + fade;
    a->reported_rx_dbm = rx_dbm + diag_rx;
    a->reported_fp_dbm = a->fp_dbm + diag_fp;
    const double path_m = link.distance_m + link.nlos_bias_m +
                          (p.power_bias ? PowerRangeBiasM(rx_dbm) : 0.0) + ts_noise_m +
                          sender->params().range_bias_m + r->params().range_bias_m;
    const double flight_ps = std::max(path_m, 0.0) / kSpeedOfLight * 1e12;
    const double whole = std::floor(flight_ps);
    a->rmarker_ps = frame->rmarker_ps + static_cast<int64_t>(whole);
    a->rmarker_frac_ps = flight_ps - whole;
    // Drawn only when enabled, so that scenarios without outliers keep their random stream.
    if (p.outlier_rate > 0 && r->params().initiator) {
      std::uniform_real_distribution<double> u01(0.0, 1.0);
      if (u01(rng_) < p.outlier_rate) {
        double e = p.outlier_min_m + (p.outlier_max_m - p.outlier_min_m) * u01(rng_);
        if (u01(rng_) < 0.5) e = -std::min(e, std::max(path_m, 0.0));
        // The range moves by half the reception's timestamp shift; the air timing stays true.
        const double stamp_ps = flight_ps + 2.0 * e / kSpeedOfLight * 1e12;
        const double stamp_whole = std::floor(stamp_ps);
        a->rmarker_ps = frame->rmarker_ps + static_cast<int64_t>(stamp_whole);
        a->rmarker_frac_ps = stamp_ps - stamp_whole;
      }
    }
    a->start_ps = frame->rmarker_ps + static_cast<int64_t>(whole) - shr_ps;
    a->end_ps = frame->rmarker_ps + static_cast<int64_t>(whole) + tail_ps;
    queue_.Schedule(a->start_ps, [r, a] { r->OnArrivalStart(a); });
    queue_.Schedule(a->end_ps, [r, a] { r->OnArrivalEnd(a); });
  }
}

}  // namespace uwb::sim
