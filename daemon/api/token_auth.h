// API access tokens: roles, generation, hashing and the in-memory registry that checks bearer tokens.
//
// Token text: "uwb_<id>_<secret>", id = 12 hex characters (public, shown in listings), secret = 32
// random bytes as 64 hex characters. Stored: BLAKE2b-256 (libsodium crypto_generichash) of the whole
// token text, keyed by nothing — the secret has 256 bits of entropy, so no slow KDF is needed.
// Verification looks the id up and compares hashes in constant time (sodium_memcmp).
// Roles are ordered: viewer < operator < admin; a role may do what the lower ones may.
// Thread-safety: TokenRegistry is safe from any thread (one mutex); the functions are reentrant.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/store/store_types.h"

namespace uwb {

enum class ApiRole : uint8_t { kViewer = 1, kOperator = 2, kAdmin = 3 };
const char* ApiRoleName(ApiRole role);                     // "viewer" | "operator" | "admin"
std::optional<ApiRole> ParseApiRole(std::string_view name);

// BLAKE2b-256 of `token`.
std::vector<uint8_t> HashToken(std::string_view token);

struct NewToken {
  ApiTokenRecord record;  // what the store keeps (hash only)
  std::string secret;     // the bearer token, shown once
};
// A fresh random token. REQUIRES sodium_init() succeeded.
NewToken GenerateToken(const std::string& name, ApiRole role, const std::string& created_by, int64_t now_ms);

// The id part of "uwb_<id>_<secret>", or "" when `token` is not of that form.
std::string TokenId(std::string_view token);

struct TokenIdentity {
  std::string id;
  std::string name;
  ApiRole role = ApiRole::kViewer;
};

class TokenRegistry {
 public:
  // Replaces the whole set (at start, from the store). Records with an unknown role are skipped.
  void Load(const std::vector<ApiTokenRecord>& tokens);
  void Add(const ApiTokenRecord& token);
  void Remove(const std::string& id);
  size_t size() const;
  // Changes whenever a token may have become invalid (Load, Remove): long-running calls (streams)
  // verify their token again when it differs from the value they saw.
  uint64_t generation() const { return generation_.load(std::memory_order_acquire); }
  // The identity of a valid token, or none.
  std::optional<TokenIdentity> Verify(std::string_view token) const;

 private:
  struct Entry {
    std::string name;
    ApiRole role;
    std::vector<uint8_t> hash;
  };
  mutable std::mutex mu_;
  std::map<std::string, Entry, std::less<>> tokens_;
  std::atomic<uint64_t> generation_{0};
};

// The token of an "Authorization: Bearer <token>" header value, or "" when it is not one.
std::string_view BearerToken(std::string_view header_value);

}  // namespace uwb
