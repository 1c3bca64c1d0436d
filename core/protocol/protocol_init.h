// ProtocolInit: one-time initialisation of the cryptography under core/protocol (libsodium).
//
// Who calls it: the program, once, before any other core/protocol call that touches cryptography
// (frame_seal.h, session_keys.h, frame_codec.h): firmware in its startup task, uwbd and tools in
// main(), tests in their fixtures. GenerateKeyPair() also calls it itself, because it needs the
// random number generator. Idempotent and thread-safe (sodium_init() is); cheap after the first call.
#pragma once

#include "core/common/status.h"

namespace uwb {

// kInternal when libsodium cannot initialise (no usable entropy source on this platform).
Status ProtocolInit();

}  // namespace uwb
