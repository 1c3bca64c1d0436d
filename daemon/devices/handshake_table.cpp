#include "daemon/devices/handshake_table.h"

#include <algorithm>

#include "core/protocol/frame_seal.h"

namespace uwb {

HandshakeTable::HandshakeTable(size_t capacity, size_t per_device, int64_t lifetime_ns)
    : capacity_(std::max<size_t>(1, capacity)), per_device_(std::max<size_t>(1, per_device)), lifetime_ns_(lifetime_ns) {}

HandshakeTable::~HandshakeTable() {
  for (auto& [id, list] : by_device_) {
    for (Entry& e : list) {
      WipeKey(&e.h.keys.rx);
      WipeKey(&e.h.keys.tx);
    }
  }
}

void HandshakeTable::Erase(std::vector<Entry>& list, size_t i) {
  WipeKey(&list[i].h.keys.rx);
  WipeKey(&list[i].h.keys.tx);
  list.erase(list.begin() + std::ptrdiff_t(i));
  --count_;
}

void HandshakeTable::EvictOldest() {
  while (!order_.empty()) {
    const auto [id, seq] = order_.front();
    order_.pop_front();
    auto it = by_device_.find(id);
    if (it == by_device_.end()) continue;
    auto& list = it->second;
    for (size_t i = 0; i < list.size(); ++i) {
      if (list[i].seq != seq) continue;
      Erase(list, i);
      if (list.empty()) by_device_.erase(it);
      return;
    }
  }
}

void HandshakeTable::Add(const PublicKey& board_public, uint64_t device_id, const HandshakeNonces& nonces,
                         const SessionKeys& keys, int64_t now_ns) {
  auto& list = by_device_[device_id];
  for (size_t i = 0; i < list.size();) {
    if (list[i].h.expires_ns <= now_ns) Erase(list, i);
    else ++i;
  }
  while (list.size() >= per_device_) Erase(list, 0);
  Entry e;
  e.h.device_id = device_id;
  e.h.board_public = board_public;
  e.h.nonces = nonces;
  e.h.keys = keys;
  e.h.expires_ns = now_ns + lifetime_ns_;
  e.seq = next_seq_++;
  list.push_back(e);
  WipeKey(&e.h.keys.rx);
  WipeKey(&e.h.keys.tx);
  ++count_;
  order_.emplace_back(device_id, list.back().seq);
  while (count_ > capacity_) EvictOldest();
  // order_ keeps stale pairs of entries that went by Prove/Expire: compact now and then.
  if (order_.size() > 4 * capacity_) {
    std::deque<std::pair<uint64_t, uint64_t>> live;
    for (const auto& p : order_) {
      auto it = by_device_.find(p.first);
      if (it == by_device_.end()) continue;
      for (const Entry& x : it->second) {
        if (x.seq == p.second) {
          live.push_back(p);
          break;
        }
      }
    }
    order_.swap(live);
  }
}

bool HandshakeTable::Has(uint64_t device_id, int64_t now_ns) const {
  auto it = by_device_.find(device_id);
  if (it == by_device_.end()) return false;
  for (const Entry& e : it->second) {
    if (e.h.expires_ns > now_ns) return true;
  }
  return false;
}

std::optional<PendingHandshake> HandshakeTable::Prove(const FrameHeader& header, std::span<const uint8_t> datagram,
                                                      std::span<uint8_t> payload_out, size_t* payload_size,
                                                      int64_t now_ns) {
  if (!header.sealed() || header.direction() != Direction::kUplink) return std::nullopt;
  auto it = by_device_.find(header.device_id);
  if (it == by_device_.end()) return std::nullopt;
  auto& list = it->second;
  // Newest first: the board answers the latest Challenge.
  for (size_t k = list.size(); k-- > 0;) {
    if (list[k].h.expires_ns <= now_ns) continue;
    const Result<size_t> opened = OpenFrame(datagram, list[k].h.keys.rx, payload_out);
    if (!opened.ok()) continue;
    *payload_size = opened.value();
    PendingHandshake out = list[k].h;
    Erase(list, k);
    if (list.empty()) by_device_.erase(it);
    return out;
  }
  return std::nullopt;
}

void HandshakeTable::Expire(int64_t now_ns) {
  for (auto it = by_device_.begin(); it != by_device_.end();) {
    auto& list = it->second;
    for (size_t i = 0; i < list.size();) {
      if (list[i].h.expires_ns <= now_ns) Erase(list, i);
      else ++i;
    }
    it = list.empty() ? by_device_.erase(it) : std::next(it);
  }
}

}  // namespace uwb
