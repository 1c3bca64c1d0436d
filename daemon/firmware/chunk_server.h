// ChunkServer: serves firmware images to boards over the device protocol (issue 14; wire contract in
// proto/uwb/v1/device.proto, OtaOffer / OtaChunkRequest / OtaChunk; docs/protocol.md "Firmware
// updates").
//
// A board that accepted an OtaOffer (from_gateway) asks for [offset, offset + length) of the image
// file with OtaChunkRequest; the server answers with OtaChunk messages of at most chunk_size bytes,
// one per datagram, from `offset` on. A new request of the same board replaces what is still queued
// for it (its offset is the first byte the board lacks, so it also acknowledges the rest; chunks its
// have_mask marks as held, beyond a lost one, are skipped and never sent again). Requests
// for an unknown image, an offset at or past the end of the file, or a length of 0 are dropped and
// counted in uwbd_ota_chunk_requests_dropped_total{reason}.
//
// Pacing: every chunk's bytes are taken from the board's token bucket (board_rate_bytes_per_s) and
// from the site's (site_rate_bytes_per_s); a chunk goes out only when both hold its size, so the OTA
// traffic of the whole site stays within the site budget and ranging and positions keep theirs.
// Boards are served round-robin. Each bucket holds at most `burst_ms` of its rate (at least one chunk).
//
// Calls: FirmwareImageSource (FindImage, ReadImage: a pread of <= 1 KiB per chunk from the blob),
// `send` for each chunk. Time: explicit monotonic ns on every call. Thread-safety: none; the core
// thread only.
#pragma once

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <vector>

#include "core/common/status.h"
#include "daemon/firmware/firmware_repository.h"
#include "daemon/firmware/token_bucket.h"
#include "uwb/v1/device.pb.h"

namespace uwb {

class Counter;
class MetricsRegistry;

struct ChunkServerOptions {
  uint32_t board_rate_bytes_per_s = 64 * 1024;    // per board (setting ota_board_rate_bytes_per_s)
  uint32_t site_rate_bytes_per_s = 1024 * 1024;   // all boards together (setting ota_site_rate_bytes_per_s)
  uint32_t chunk_size = 1024;                    // bytes per OtaChunk, 64..1024 (OtaOffer.chunk_size)
  uint32_t window_chunks = 8;                    // OtaOffer.window_chunks, 1..16
  // OtaOffer.window_timeout_ms; 0: derived from the rates (DerivedWindowTimeoutMs).
  uint32_t window_timeout_ms = 0;
  uint32_t burst_ms = 100;                       // bucket depth, in ms of its rate
};

class ChunkServer {
 public:
  // Sends one chunk to the board in its own datagram; false when the board has no session (its
  // queue is then dropped: it asks again after window_timeout_ms).
  using SendChunk = std::function<bool(uint64_t device_id, const v1::OtaChunk& chunk)>;

  // kInvalidArgument naming the option for a chunk size outside 64..1024, window outside 1..16 or a
  // zero rate.
  static Status Validate(const ChunkServerOptions& options);
  // The window timeout a board gets when options.window_timeout_ms is 0, in ms: one window
  // (window_chunks x chunk_size) at min(board rate, site rate), plus kWindowTimeoutMarginMs for the
  // round trip, the queue behind other boards' chunks at the site rate and a loaded host's
  // scheduling; clamped to kMinWindowTimeoutMs..kMaxWindowTimeoutMs. The board restarts its deadline
  // at every chunk it stores, so in a loss-free transfer it fires only when the board's chunks come
  // further apart than that (docs/protocol.md "Firmware updates" has the arithmetic).
  static uint32_t DerivedWindowTimeoutMs(const ChunkServerOptions& options);
  static constexpr uint32_t kWindowTimeoutMarginMs = 150;
  static constexpr uint32_t kMinWindowTimeoutMs = 200;
  static constexpr uint32_t kMaxWindowTimeoutMs = 2000;
  // REQUIRES Validate(options).ok(). `images` must outlive the server (or be replaced first).
  ChunkServer(ChunkServerOptions options, const FirmwareImageSource& images, SendChunk send, MetricsRegistry& metrics);
  // Serves from `images` from now on (uwbd attaches the repository once it is open).
  void set_images(const FirmwareImageSource& images) { images_ = &images; }

  // The offer that makes a board download image `image_id` from this gateway: version, size_bytes,
  // sha256, the 160-byte header, from_gateway, chunk_size, window_chunks, window_timeout_ms (the
  // option, or DerivedWindowTimeoutMs when it is 0).
  // kNotFound when the repository does not serve that image.
  Result<v1::OtaOffer> MakeOffer(uint32_t image_id) const;

  void OnChunkRequest(uint64_t device_id, const v1::OtaChunkRequest& request, int64_t now_ns);
  // Sends every chunk the budgets allow at `now_ns`. Returns when the next one may go (INT64_MAX
  // when nothing is queued).
  int64_t Pump(int64_t now_ns);
  // Drops the board's queue (rejected, session gone).
  void Forget(uint64_t device_id);

  struct Counters {
    uint64_t chunks_sent = 0;
    uint64_t bytes_sent = 0;  // OtaChunk.data bytes
    uint64_t requests = 0;    // accepted requests
    uint64_t dropped_unknown_image = 0;
    uint64_t dropped_past_end = 0;
    uint64_t dropped_empty = 0;
    uint64_t send_failed = 0;
    uint64_t chunks_skipped = 0;  // held by the board (have_mask): not sent
  };
  const Counters& counters() const { return counters_; }
  size_t queued_boards() const { return queue_.size(); }
  const ChunkServerOptions& options() const { return options_; }

 private:
  struct Pending {
    uint32_t image_id = 0;
    uint32_t next = 0;  // next byte to send
    uint32_t end = 0;   // one past the last byte asked for
    uint32_t base = 0;  // the request's offset: bit i of `held` is the chunk at base + i x chunk_size
    uint32_t held = 0;  // the request's have_mask
  };
  double Capacity(uint32_t rate) const;

  ChunkServerOptions options_;
  const FirmwareImageSource* images_;
  SendChunk send_;
  TokenBucket site_;
  bool site_started_ = false;
  std::map<uint64_t, Pending> queue_;  // boards with bytes to send
  std::map<uint64_t, TokenBucket> buckets_;  // per board, kept between requests so a board cannot reset its budget
  uint64_t cursor_ = 0;  // round-robin: serve boards after this id first
  v1::OtaChunk chunk_;   // reused
  std::vector<uint8_t> buf_;
  Counters counters_;
  Counter* sent_chunks_ = nullptr;
  Counter* sent_bytes_ = nullptr;
  Counter* skipped_chunks_ = nullptr;
  Counter* dropped_unknown_ = nullptr;
  Counter* dropped_past_end_ = nullptr;
  Counter* dropped_empty_ = nullptr;
};

}  // namespace uwb
