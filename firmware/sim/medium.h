// Medium: the shared UWB channel all SimRadios of one simulation transmit into.
//
// When a radio launches a frame the medium evaluates the link to every other attached radio at the
// frame's time (Propagation), adds both boards' range_bias_m to the path, draws the per-frame
// randomness (fading, timestamp noise, diagnostic noise, gross outliers at initiators: see
// ChannelParams::outlier_rate) and schedules the frame's arrival start (preamble at the receiving
// antenna) and end at that radio. Each receiving SimRadio decides what it hears (see sim_radio.h).
// The medium keeps the counters and an optional trace of every radio-level event for determinism
// checks and reports.
//
// Ownership: the medium references the EventQueue (must outlive it); radios attach themselves on
// construction and detach on destruction. Not thread-safe: one simulation thread.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "firmware/hal/radio.h"
#include "firmware/sim/event_queue.h"
#include "firmware/sim/propagation.h"

namespace uwb::sim {

class SimRadio;

// A frame on the air. Times are true simulated times at the transmitting antenna, ps.
struct AirFrame {
  uint32_t sender_id = 0;
  hal::PhyConfig phy;
  std::vector<uint8_t> payload;  // without FCS
  int64_t start_ps = 0;          // first preamble symbol leaves the antenna
  int64_t rmarker_ps = 0;        // RMARKER leaves the antenna
  int64_t end_ps = 0;            // last bit leaves the antenna
  double sender_ppm = 0;         // sender's crystal offset at launch
  Eigen::Vector3d position{0, 0, 0};
  int64_t abort_ps = std::numeric_limits<int64_t>::max();  // set if the sender cut it (TRXOFF)
};

// One frame as seen at one receiver.
struct Arrival {
  std::shared_ptr<const AirFrame> frame;
  int64_t start_ps = 0, end_ps = 0;  // preamble start / last bit at the receiving antenna
  int64_t rmarker_ps = 0;            // first-path RMARKER at the antenna (with bias and noise)
  double rmarker_frac_ps = 0;        // sub-ps part of it, [0, 1)
  double rx_dbm = 0, fp_dbm = 0;     // true (faded) powers
  double reported_rx_dbm = 0, reported_fp_dbm = 0;  // with diagnostic noise
  Link link;
  bool overlapped = false;       // another same-channel frame overlapped it at this receiver
  double interference_mw = 0;    // summed power of the frames that overlapped it
};

struct MediumCounters {
  uint64_t frames_sent = 0;           // frames launched
  uint64_t frames_received = 0;       // delivered as kPacketReceived
  uint64_t collisions = 0;            // frames a receiver locked on and lost to an overlap
  uint64_t decode_failures = 0;       // lost to the PER draw, a PHY mismatch or a cut frame
  uint64_t missed_not_listening = 0;  // detectable arrivals at a receiver that was not listening
  uint64_t rx_timeouts = 0;
  uint64_t late_tx = 0;               // delayed TX refused as late
  uint64_t aborted_tx = 0;            // transmissions cut by Idle()
};

enum class TraceKind : uint8_t { kTxStart, kTxDone, kRxOk, kRxFailed, kCollision, kRxTimeout, kLateTx };

struct TraceRecord {
  int64_t t_ps = 0;
  uint32_t board = 0;   // the radio the event happened at
  TraceKind kind = TraceKind::kTxStart;
  uint32_t peer = 0;    // sender of the frame for RX records, else 0
  uint64_t timestamp = 0;  // device timestamp (TX or RX), else 0

  friend bool operator==(const TraceRecord&, const TraceRecord&) = default;
};

class Medium {
 public:
  Medium(EventQueue& queue, const ChannelParams& channel, std::vector<Wall> walls,
         std::vector<Box> boxes, uint64_t seed);
  Medium(const Medium&) = delete;
  Medium& operator=(const Medium&) = delete;

  EventQueue& queue() { return queue_; }
  const Propagation& propagation() const { return propagation_; }
  const MediumCounters& counters() const { return counters_; }
  // Receives every trace record as it happens (null: tracing off).
  void SetTraceSink(std::function<void(const TraceRecord&)> sink) { trace_ = std::move(sink); }

  // --- used by SimRadio ---
  void Attach(SimRadio* radio);
  void Detach(SimRadio* radio);
  void Launch(const std::shared_ptr<AirFrame>& frame, const SimRadio* sender);
  MediumCounters& mutable_counters() { return counters_; }
  std::mt19937_64& rng() { return rng_; }
  void Trace(const TraceRecord& record) {
    if (trace_) trace_(record);
  }

 private:
  EventQueue& queue_;
  Propagation propagation_;
  std::mt19937_64 rng_;
  std::vector<SimRadio*> radios_;
  MediumCounters counters_;
  std::function<void(const TraceRecord&)> trace_;
};

}  // namespace uwb::sim
