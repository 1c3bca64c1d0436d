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

#include <string>

#include "core/protocol/session_keys.h"

namespace uwb {

// Creates `dir` (and parents) if absent, the leaf with mode 0700. An existing directory is kept;
// if it is accessible to group or others, *warning says so. False with *error on failure.
bool EnsureStateDir(const std::string& dir, std::string* error, std::string* warning);

// Loads <dir>/gateway.key, or creates a fresh pair if absent (*created = true). (Re)writes
// gateway.pub when it is missing or does not match. False with *error for an unreadable or malformed
// key file (it is never overwritten).
bool LoadOrCreateGatewayKey(const std::string& dir, KeyPair* key, bool* created, std::string* error);

std::string HexEncode(const uint8_t* data, size_t n);
// Exactly 2*n hex digits (either case) into data; false otherwise.
bool HexDecode(std::string_view hex, uint8_t* data, size_t n);

}  // namespace uwb
