#include "daemon/firmware/chunk_server.h"

#include <algorithm>
#include <climits>

#include "daemon/metrics/metrics_registry.h"

namespace uwb {

Status ChunkServer::Validate(const ChunkServerOptions& o) {
  if (o.chunk_size < 64 || o.chunk_size > 1024) {
    return Status(StatusCode::kInvalidArgument, "ota chunk_size " + std::to_string(o.chunk_size) + ": outside 64..1024");
  }
  if (o.window_chunks < 1 || o.window_chunks > 16) {
    return Status(StatusCode::kInvalidArgument, "ota window_chunks " + std::to_string(o.window_chunks) + ": outside 1..16");
  }
  if (o.board_rate_bytes_per_s == 0) return Status(StatusCode::kInvalidArgument, "ota_board_rate_bytes_per_s: must be > 0");
  if (o.site_rate_bytes_per_s == 0) return Status(StatusCode::kInvalidArgument, "ota_site_rate_bytes_per_s: must be > 0");
  return Status::Ok();
}

ChunkServer::ChunkServer(ChunkServerOptions options, const FirmwareImageSource& images, SendChunk send,
                         MetricsRegistry& metrics)
    : options_(options), images_(&images), send_(std::move(send)), buf_(options.chunk_size) {
  sent_chunks_ = &metrics.AddCounter("uwbd_ota_chunks_sent_total", "OtaChunk messages sent to boards.");
  sent_bytes_ = &metrics.AddCounter("uwbd_ota_chunk_bytes_sent_total", "Image bytes sent to boards in OtaChunks.");
  skipped_chunks_ = &metrics.AddCounter("uwbd_ota_chunks_skipped_total",
                                       "OtaChunks not sent because the board's request said it holds them (have_mask).");
  CounterFamily& dropped = metrics.AddCounterFamily(
      "uwbd_ota_chunk_requests_dropped_total", "OtaChunkRequests dropped, by reason.", {"reason"});
  dropped_unknown_ = &dropped.WithLabels({"unknown_image"});
  dropped_past_end_ = &dropped.WithLabels({"offset_past_end"});
  dropped_empty_ = &dropped.WithLabels({"empty"});
}

uint32_t ChunkServer::DerivedWindowTimeoutMs(const ChunkServerOptions& o) {
  const uint64_t window_bytes = uint64_t(o.window_chunks) * o.chunk_size;
  const uint64_t rate = std::max<uint64_t>(1, std::min(o.board_rate_bytes_per_s, o.site_rate_bytes_per_s));
  const uint64_t ms = (window_bytes * 1000 + rate - 1) / rate + kWindowTimeoutMarginMs;
  return uint32_t(std::clamp<uint64_t>(ms, kMinWindowTimeoutMs, kMaxWindowTimeoutMs));
}

double ChunkServer::Capacity(uint32_t rate) const {
  return std::max<double>(options_.chunk_size, double(rate) * options_.burst_ms / 1000.0);
}

Result<v1::OtaOffer> ChunkServer::MakeOffer(uint32_t image_id) const {
  std::optional<StoredImage> img = images_->FindImage(image_id);
  if (!img) return Status(StatusCode::kNotFound, "firmware image " + std::to_string(image_id) + " is not served");
  v1::OtaOffer offer;
  offer.set_version(img->version);
  offer.set_size_bytes(img->size_bytes);
  offer.set_sha256(img->payload_sha256.data(), img->payload_sha256.size());
  offer.set_chunk_size(options_.chunk_size);
  offer.set_from_gateway(true);
  offer.set_image_id(image_id);
  offer.set_header(img->header.data(), img->header.size());
  offer.set_window_chunks(options_.window_chunks);
  offer.set_window_timeout_ms(options_.window_timeout_ms != 0 ? options_.window_timeout_ms
                                                               : DerivedWindowTimeoutMs(options_));
  return offer;
}

void ChunkServer::OnChunkRequest(uint64_t device_id, const v1::OtaChunkRequest& r, int64_t now_ns) {
  std::optional<StoredImage> img = images_->FindImage(r.image_id());
  if (!img) {
    ++counters_.dropped_unknown_image;
    dropped_unknown_->Increment();
    return;
  }
  if (r.offset() >= img->size_bytes) {
    ++counters_.dropped_past_end;
    dropped_past_end_->Increment();
    return;
  }
  if (r.length() == 0) {
    ++counters_.dropped_empty;
    dropped_empty_->Increment();
    return;
  }
  ++counters_.requests;
  const uint64_t window = uint64_t(options_.window_chunks) * options_.chunk_size;
  const uint64_t end = std::min<uint64_t>({uint64_t(r.offset()) + std::min<uint64_t>(r.length(), window), img->size_bytes});
  queue_[device_id] = Pending{r.image_id(), r.offset(), uint32_t(end), r.offset(), r.have_mask()};
  if (!buckets_.contains(device_id)) {
    buckets_[device_id] = TokenBucket(options_.board_rate_bytes_per_s, Capacity(options_.board_rate_bytes_per_s), now_ns);
  }
  if (!site_started_) {
    site_ = TokenBucket(options_.site_rate_bytes_per_s, Capacity(options_.site_rate_bytes_per_s), now_ns);
    site_started_ = true;
  }
}

int64_t ChunkServer::Pump(int64_t now_ns) {
  if (queue_.empty()) return INT64_MAX;
  site_.Refill(now_ns);
  int64_t next = INT64_MAX;
  bool progress = true;
  std::vector<uint64_t> order;
  while (progress && !queue_.empty()) {
    progress = false;
    next = INT64_MAX;
    // Round-robin: the boards after the last one served, then the rest.
    order.clear();
    for (auto it = queue_.upper_bound(cursor_); it != queue_.end(); ++it) order.push_back(it->first);
    for (auto it = queue_.begin(); it != queue_.end() && it->first <= cursor_; ++it) order.push_back(it->first);
    for (uint64_t id : order) {
      auto it = queue_.find(id);
      Pending& p = it->second;
      // Chunks the board said it holds are not sent again.
      while (p.next < p.end && p.held != 0 && (p.next - p.base) % options_.chunk_size == 0 &&
             (p.next - p.base) / options_.chunk_size < 32 && ((p.held >> ((p.next - p.base) / options_.chunk_size)) & 1u)) {
        p.next += std::min(options_.chunk_size, p.end - p.next);
        ++counters_.chunks_skipped;
        skipped_chunks_->Increment();
      }
      if (p.next >= p.end) {
        queue_.erase(it);
        continue;
      }
      TokenBucket& board = buckets_[id];
      board.Refill(now_ns);
      const uint32_t n = std::min(options_.chunk_size, p.end - p.next);
      if (!board.CanTake(n)) {
        next = std::min(next, board.ReadyAt(n, now_ns));
        continue;
      }
      if (!site_.CanTake(n)) {
        next = std::min(next, site_.ReadyAt(n, now_ns));
        return next;
      }
      Result<size_t> got = images_->ReadImage(p.image_id, p.next, std::span<uint8_t>(buf_.data(), n));
      if (!got.ok() || *got == 0) {  // deleted meanwhile, or a read error: the board asks again
        queue_.erase(it);
        continue;
      }
      chunk_.set_image_id(p.image_id);
      chunk_.set_offset(p.next);
      chunk_.set_data(buf_.data(), *got);
      board.Take(double(*got));
      site_.Take(double(*got));
      cursor_ = id;
      progress = true;
      if (!send_(id, chunk_)) {
        ++counters_.send_failed;
        queue_.erase(it);
        continue;
      }
      ++counters_.chunks_sent;
      counters_.bytes_sent += *got;
      sent_chunks_->Increment();
      sent_bytes_->Increment(*got);
      p.next += uint32_t(*got);
      if (p.next >= p.end) queue_.erase(it);
    }
  }
  return queue_.empty() ? INT64_MAX : next;
}

void ChunkServer::Forget(uint64_t device_id) {
  queue_.erase(device_id);
  buckets_.erase(device_id);
}

}  // namespace uwb
