// The daemon's state directory and the gateway's long-term X25519 key pair in it.
//
// Files: <state_dir>/gateway.key  the secret key, 64 lower-case hex digits + '\n', mode 0600
//        <state_dir>/gateway.pub  the public key, 64 lower-case hex digits + '\n' (for provisioning
//                                 boards and `uwbsim --gateway-key`), mode 0644 within the dir's 0700
// The key pair is the crypto_kx pair of core/protocol/session_keys.h (public = X25519 base-point
// multiple of the secret). Files are written to a temporary name, fsynced and renamed, so a crash
// never leaves a half-written key.
// Thread-safety: call from one thread at start-up.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/common/status.h"
#include "core/protocol/session_keys.h"

namespace uwb {

// Creates `dir` (and parents) if absent, the leaf with mode 0700. An existing directory is kept;
// if it is accessible to group or others, *warning says so (else it is cleared). Errors:
// kFailedPrecondition (exists and is not a directory), kUnavailable (mkdir/chmod failed, with errno).
Status EnsureStateDir(const std::string& dir, std::string* warning);

// What LoadOrCreateGatewayKey may do when gateway.key is absent. Approved boards are pinned to the
// gateway's public key: a new key locks every one of them out until it is re-provisioned, so a
// missing key with approved boards is refused unless `allow_new_key` (uwbd --new-gateway-key).
struct GatewayKeyPolicy {
  // Called only when gateway.key is absent: the number of boards the database lists as approved,
  // or the failure when it cannot be read (then nothing is created). Unset: none.
  std::function<Result<int64_t>()> count_approved_boards;
  bool allow_new_key = false;
};

struct GatewayKeyOutcome {
  bool created = false;               // a new pair was made (gateway.key was absent)
  std::vector<std::string> warnings;  // e.g. key readable by group/others, new key with approved boards
};

// Loads <dir>/gateway.key, or creates a fresh pair if absent and `policy` allows it. (Re)writes
// gateway.pub when it is missing or does not match. A key file readable by group or others gives a
// warning (it is loaded; chmod 0600 fixes it). Errors, each naming the file: kUnavailable (cannot
// read/write it), kDataLoss (malformed key file; it is never overwritten), kFailedPrecondition (a
// missing key that `policy` refuses; the message says how to restore it), or the code of
// count_approved_boards' failure.
Status LoadOrCreateGatewayKey(const std::string& dir, const GatewayKeyPolicy& policy, KeyPair* key,
                              GatewayKeyOutcome* outcome);

std::string HexEncode(const uint8_t* data, size_t n);
// Exactly 2*n hex digits (either case) into data; false otherwise.
bool HexDecode(std::string_view hex, uint8_t* data, size_t n);

}  // namespace uwb
