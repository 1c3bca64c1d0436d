#include "daemon/api/token_auth.h"

#include <sodium.h>

namespace uwb {
namespace {

std::string Hex(const uint8_t* p, size_t n) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out(2 * n, '0');
  for (size_t i = 0; i < n; ++i) {
    out[2 * i] = kDigits[p[i] >> 4];
    out[2 * i + 1] = kDigits[p[i] & 15];
  }
  return out;
}

bool IsHex(std::string_view s) {
  for (char c : s) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

constexpr size_t kIdHex = 12;
constexpr size_t kSecretHex = 64;

}  // namespace

const char* ApiRoleName(ApiRole role) {
  switch (role) {
    case ApiRole::kViewer: return "viewer";
    case ApiRole::kOperator: return "operator";
    case ApiRole::kAdmin: return "admin";
  }
  return "viewer";
}

std::optional<ApiRole> ParseApiRole(std::string_view name) {
  if (name == "viewer") return ApiRole::kViewer;
  if (name == "operator") return ApiRole::kOperator;
  if (name == "admin") return ApiRole::kAdmin;
  return std::nullopt;
}

std::vector<uint8_t> HashToken(std::string_view token) {
  std::vector<uint8_t> out(crypto_generichash_BYTES);
  crypto_generichash(out.data(), out.size(), reinterpret_cast<const unsigned char*>(token.data()), token.size(),
                     nullptr, 0);
  return out;
}

NewToken GenerateToken(const std::string& name, ApiRole role, const std::string& created_by, int64_t now_ms) {
  uint8_t id[kIdHex / 2];
  uint8_t secret[kSecretHex / 2];
  randombytes_buf(id, sizeof id);
  randombytes_buf(secret, sizeof secret);
  NewToken t;
  t.record.id = Hex(id, sizeof id);
  t.secret = "uwb_" + t.record.id + "_" + Hex(secret, sizeof secret);
  sodium_memzero(secret, sizeof secret);
  t.record.name = name;
  t.record.role = ApiRoleName(role);
  t.record.secret_hash = HashToken(t.secret);
  t.record.created_at_ms = now_ms;
  t.record.created_by = created_by;
  return t;
}

std::string TokenId(std::string_view token) {
  if (token.size() != 4 + kIdHex + 1 + kSecretHex || token.substr(0, 4) != "uwb_" || token[4 + kIdHex] != '_') {
    return "";
  }
  const std::string_view id = token.substr(4, kIdHex);
  if (!IsHex(id) || !IsHex(token.substr(4 + kIdHex + 1))) return "";
  return std::string(id);
}

void TokenRegistry::Load(const std::vector<ApiTokenRecord>& tokens) {
  std::lock_guard<std::mutex> lock(mu_);
  tokens_.clear();
  for (const auto& t : tokens) {
    if (auto role = ParseApiRole(t.role)) tokens_[t.id] = Entry{t.name, *role, t.secret_hash};
  }
  generation_.fetch_add(1, std::memory_order_acq_rel);
}

void TokenRegistry::Add(const ApiTokenRecord& t) {
  auto role = ParseApiRole(t.role);
  if (!role) return;
  std::lock_guard<std::mutex> lock(mu_);
  tokens_[t.id] = Entry{t.name, *role, t.secret_hash};
}

void TokenRegistry::Remove(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  tokens_.erase(id);
  generation_.fetch_add(1, std::memory_order_acq_rel);
}

size_t TokenRegistry::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return tokens_.size();
}

std::optional<TokenIdentity> TokenRegistry::Verify(std::string_view token) const {
  const std::string id = TokenId(token);
  if (id.empty()) return std::nullopt;
  const std::vector<uint8_t> hash = HashToken(token);
  std::lock_guard<std::mutex> lock(mu_);
  auto it = tokens_.find(id);
  if (it == tokens_.end() || it->second.hash.size() != hash.size()) return std::nullopt;
  if (sodium_memcmp(it->second.hash.data(), hash.data(), hash.size()) != 0) return std::nullopt;
  return TokenIdentity{id, it->second.name, it->second.role};
}

std::string_view BearerToken(std::string_view v) {
  constexpr std::string_view kPrefix = "Bearer ";
  if (v.size() <= kPrefix.size()) return {};
  for (size_t i = 0; i < kPrefix.size(); ++i) {
    const char a = v[i], b = kPrefix[i];
    if ((a | 0x20) != (b | 0x20)) return {};
  }
  v.remove_prefix(kPrefix.size());
  while (!v.empty() && v.front() == ' ') v.remove_prefix(1);
  while (!v.empty() && (v.back() == ' ' || v.back() == '\r')) v.remove_suffix(1);
  return v;
}

}  // namespace uwb
