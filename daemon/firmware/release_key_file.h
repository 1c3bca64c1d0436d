// Release key files (issue 14; docs/formats.md, "Release key files"): what `uwbctl firmware keygen`
// writes and what uwbd's ota_release_keys setting and `uwbctl firmware sign` read.
//
//   KEY      the Ed25519 secret key (libsodium layout, 64 bytes) as 128 lower-case hex digits + '\n',
//            mode 0600
//   KEY.pub  the public key (32 bytes) as 64 lower-case hex digits + '\n', mode 0644
// Both are written to a temporary name, fsynced and renamed. Leading/trailing white space is ignored
// when reading. Requires ProtocolInit() (libsodium). Thread-safety: reentrant.
#pragma once

#include <string>

#include "core/common/status.h"
#include "core/ota/firmware_image.h"

namespace uwb {

// kNotFound (cannot read, with errno text), kInvalidArgument naming the file ("... is not 64 hex
// digits") for a malformed key.
Result<ota::ReleasePublicKey> ReadReleasePublicKey(const std::string& path);
// Also checks that the secret key's public half is what it claims to be (libsodium's layout keeps a
// copy): kInvalidArgument otherwise.
Result<ota::ReleaseSecretKey> ReadReleaseSecretKey(const std::string& path);

// Writes `path` (secret, 0600) and `path`.pub. kAlreadyExists if either exists (a release key is
// never overwritten), kUnavailable naming the file on a write failure.
Status WriteReleaseKeyPair(const std::string& path, const ota::ReleasePublicKey& public_key,
                           const ota::ReleaseSecretKey& secret_key);

// Lower-case hex of the key id, 16 digits.
std::string KeyIdHex(const ota::KeyId& id);

}  // namespace uwb
