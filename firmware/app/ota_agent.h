// OtaAgent: the board's end of a firmware update (issue 14; docs/protocol.md, "Firmware updates").
//
// Download (into the inactive image slot of hal::Flash):
//   OtaOffer -> the offer is checked (from_gateway, image_id != 0, header exactly 160 bytes and
//   decodable, size_bytes = 160 + payload size, sha256 and version equal to the header's, chunk_size
//   64..1024, window_chunks 1..16, the image fits the slot) and the header by ota::CheckImageHeader
//   (hardware revision, release-key signature, security version >= the stored minimum); a refusal
//   is OtaStatus FAILED with the OtaError and error_detail, and changes nothing else.
//   An accepted new image: the progress record is written (image id, header, 0 bytes), the slot
//   erased, the header written (bytes 0..159), then OtaChunkRequests ask for windows of
//   window_chunks x chunk_size bytes from the first missing byte. Chunks are written at their
//   offset; the next byte extends the contiguous count; a whole chunk beyond a lost one (on the
//   window's chunk grid, at most 32 chunks past the gap) is held: written too and marked, so the
//   request for the gap, which the first chunk past a gap sends at once (once per gap), carries
//   them in have_mask and the gateway skips them; when the gap fills, the count moves over them.
//   Duplicates are ignored. A completed window persists the byte count, sends OtaStatus
//   DOWNLOADING and asks for the next. No chunk for the retry time (the deadline restarts at every
//   chunk stored): the window is asked for again from the first missing byte. The retry time is
//   window_timeout_ms (0: kDefaultWindowTimeoutMs) until the first chunk, then the board's own
//   estimate of how far apart its chunks come (smoothed time between chunks + 4 x its deviation,
//   RFC 6298), at least kMinRetryNs and at most window_timeout_ms; a timeout doubles it (up to
//   window_timeout_ms) until a chunk comes. After kMaxWindowRetries silent windows in a row that also span
//   kDownloadSilenceNs the download is FAILED (DOWNLOAD) but kept, so the same offer resumes it.
//   The last byte: VERIFYING, the slot is read back and hashed; a match is READY, a mismatch is
//   FAILED HASH_MISMATCH (the progress is dropped).
//   Resume: the progress record survives resets and power cuts; after a boot the state is
//   DOWNLOADING (waiting for the offer) and an offer with the same image_id and header continues
//   from the persisted byte count (NOR: re-writing the same bytes is harmless); another image_id
//   starts over. A complete download is verified again at boot (READY or FAILED).
// Apply / trial (boot_control.h): Apply() (OTA_APPLY) in READY marks the slot for a trial boot and
// the board resets. Booted on trial, the state is TRIAL until Service() sees the health check pass
// (OtaHealth all true) -> confirmed, APPLIED; or the health_check_ns deadline pass -> ROLLED_BACK
// (HEALTH_CHECK) recorded, reset_requested() (the boot loader then boots the previous slot). Abort()
// (OTA_ABORT) drops a download (FAILED ABORTED) or rolls a trial back now (ABORTED).
// Status: OtaStatus on every state change, after each window, after boot when not IDLE (held
// until the sink accepts uplinks), and again at every Welcome (OnWelcome: a new session) when not
// IDLE, so a gateway that restarted, or lost the last report with its session, learns the state;
// READY, APPLIED, ROLLED_BACK and FAILED again kStatusRepeats times, kStatusRepeatNs apart (the
// gateway ignores a repeat of what it knows). Offers while on trial, or between OTA_APPLY and its
// reset, are refused BUSY.
//
// Storage: the boot control record (boot_control.h) and the progress record (RecordStore, 2 x
// kOtaProgressSlotBytes). Memory: fixed buffers, no heap. Threading: one execution context.
// Ownership: flash, storage and sink are borrowed.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "core/common/status.h"
#include "core/ota/firmware_image.h"
#include "firmware/app/boot_control.h"
#include "firmware/app/record_store.h"
#include "firmware/app/uplink_sink.h"
#include "firmware/hal/flash.h"
#include "firmware/hal/storage.h"
#include "uwb/v1/device.npb.h"

namespace uwb {

inline constexpr size_t kOtaProgressSlotBytes = 192;
inline constexpr uint32_t kDefaultWindowTimeoutMs = 2000;
inline constexpr uint32_t kMaxWindowRetries = 8;
// No chunk at all for this long (and kMaxWindowRetries windows asked again) fails a download: the
// budget of 8 windows of the old fixed 2 s, whatever window_timeout_ms the offer sets.
inline constexpr int64_t kDownloadSilenceNs = 16'000'000'000;
// The shortest retry time the board's estimate may give (a loaded host or radio link jitters).
inline constexpr int64_t kMinRetryNs = 100'000'000;
inline constexpr int64_t kDefaultHealthCheckNs = 30'000'000'000;
inline constexpr uint32_t kMinChunkBytes = 64;
inline constexpr uint32_t kMaxChunkBytes = 1024;
inline constexpr uint32_t kMaxWindowChunks = 16;
// READY, APPLIED, ROLLED_BACK and FAILED (states the gateway waits for) are reported again this
// many times, this far apart, after the report of the change (a lost datagram is not final).
inline constexpr uint32_t kStatusRepeats = 5;
inline constexpr int64_t kStatusRepeatNs = 3'000'000'000;

struct OtaAgentSettings {
  uint16_t hardware_revision = 1;
  const ota::ReleasePublicKey* release_keys = nullptr;  // borrowed, release_key_count entries
  size_t release_key_count = 0;
  int64_t health_check_ns = kDefaultHealthCheckNs;
  ota::FirmwareVersion factory_version;  // the version of a slot without a header (factory image)
};

// The trial image's health, as the board sees it now.
struct OtaHealth {
  bool session_up = false;    // welcomed in a session with the gateway
  bool config_acked = false;  // acked a ConfigPush APPLIED since this boot
  bool ranged = false;        // anchor: answered a poll since boot; tag: a round with ranges
};

class OtaAgent {
 public:
  // REQUIRES: both storage regions inside storage->Size().
  OtaAgent(hal::Flash* flash, hal::Storage* storage, size_t boot_control_offset, size_t progress_offset)
      : flash_(flash), boot_(storage, boot_control_offset), progress_store_(storage, progress_offset, kOtaProgressSlotBytes) {}

  // At every boot (after the boot loader): loads both records and sets the state (see the top).
  // Without flash the agent refuses every offer (INCOMPATIBLE).
  void Start(const OtaAgentSettings& settings, UplinkSink* sink, int64_t now_ns);

  void OnOffer(const uwb_v1_OtaOffer& offer, int64_t now_ns);
  void OnChunk(const uwb_v1_OtaChunk& chunk, int64_t now_ns);
  // OTA_APPLY: READY -> the slot is marked for a trial boot; the caller resets the board. DONE, or
  // REJECTED (not READY, or the record cannot be written).
  uwb_v1_CommandResult Apply();
  // OTA_ABORT (see the top). DONE.
  uwb_v1_CommandResult Abort();
  // The gateway welcomed the board in a new session: the state is reported again (not IDLE).
  void OnWelcome();
  // Window timeouts, the trial's verdict, held status. Returns the next time (ns) it wants to run
  // (INT64_MAX for none).
  int64_t Service(int64_t now_ns, const OtaHealth& health);

  // The trial failed or was aborted: the caller resets the board (the boot loader boots the
  // previous slot).
  bool reset_requested() const { return reset_requested_; }
  uwb_v1_OtaState state() const { return state_; }
  uwb_v1_OtaError error() const { return error_; }
  uint32_t image_id() const { return image_id_; }
  uint32_t bytes_stored() const { return bytes_; }
  const ota::FirmwareVersion& running_version() const { return running_version_; }
  const BootRecord& boot_record() const { return record_; }
  uint32_t offers_refused() const { return offers_refused_; }

 private:
  bool LoadProgress();
  Status SaveProgress();
  Status ClearProgress();
  void Refuse(const uwb_v1_OtaOffer& offer, uwb_v1_OtaError error, const char* detail);
  bool SendOtaStatus(uwb_v1_OtaState state, uwb_v1_OtaError error, uint32_t image_id, uint32_t bytes,
                     const ota::FirmwareVersion& version, const char* detail);
  void SetState(uwb_v1_OtaState state, uwb_v1_OtaError error = uwb_v1_OtaError_OTA_ERROR_NONE,
                const char* detail = "");
  void SendStatus();
  void RequestWindow(int64_t now_ns);
  bool WriteChunk(uint32_t offset, const uwb_v1_OtaChunk& chunk);  // false: FAILED FLASH
  void ChunkStored(int64_t now_ns);  // times it, restarts the deadline
  int64_t RetryNs() const;
  bool PrepareSlot();  // erase + header; false (FAILED FLASH) on a flash error
  void Verify();
  void EndTrial(uwb_v1_OtaError error);
  int InactiveSlot() const;

  hal::Flash* flash_;
  BootControl boot_;
  RecordStore progress_store_;
  OtaAgentSettings settings_;
  UplinkSink* sink_ = nullptr;
  BootRecord record_;
  int running_slot_ = 0;
  ota::FirmwareVersion running_version_;
  uwb_v1_OtaState state_ = uwb_v1_OtaState_OTA_STATE_IDLE;
  uwb_v1_OtaError error_ = uwb_v1_OtaError_OTA_ERROR_NONE;
  const char* detail_ = "";
  bool status_pending_ = false;
  bool reset_requested_ = false;
  // The download (or the trial / last outcome's image, for the status).
  uint32_t image_id_ = 0;
  int slot_ = -1;
  ota::HeaderBytes header_bytes_{};
  ota::ImageHeader header_;
  ota::FirmwareVersion image_version_;
  bool has_download_ = false;  // a progress record for image_id_ exists
  bool offered_ = false;       // the gateway offered it this boot: chunks may be requested
  uint32_t size_ = 0;          // the image file: header + payload
  uint32_t bytes_ = 0;         // stored contiguously from offset 0
  uint32_t chunk_size_ = 0;
  uint32_t window_chunks_ = 0;
  int64_t window_timeout_ns_ = 0;
  uint32_t window_end_ = 0;
  int64_t window_deadline_ns_ = INT64_MAX;
  uint32_t silent_windows_ = 0;
  uint32_t gap_requested_at_ = UINT32_MAX;  // bytes_ when a gap last made OnChunk ask again
  uint32_t held_base_ = 0;  // bit i of held_: the chunk at held_base_ + i x chunk_size_ is stored
  uint32_t held_ = 0;       // chunks stored beyond a gap (bytes_ <= their offsets)
  int64_t last_chunk_ns_ = 0;  // the last chunk stored (or the offer)
  int64_t last_event_ns_ = 0;  // the last chunk stored, offer or timed-out request: the sample's start
  int64_t srtt_ns_ = 0;        // smoothed time between chunks; 0: no sample yet
  int64_t rttvar_ns_ = 0;      // its mean deviation
  int64_t retry_ns_ = 0;       // the retry time; 0: window_timeout_ns_
  bool backed_off_ = false;    // a window timed out since the last chunk
  static constexpr int64_t kRepeatUnscheduled = INT64_MIN;
  uint32_t repeats_left_ = 0;                  // repeats of the current state's report still due
  int64_t repeat_due_ns_ = kRepeatUnscheduled; // the next one; unscheduled: set by the next Service
  int64_t trial_deadline_ns_ = INT64_MAX;
  uint32_t offers_refused_ = 0;
};

}  // namespace uwb
