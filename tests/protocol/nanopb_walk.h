// Generic walks over nanopb messages through their field descriptors. Test-only code.
#pragma once

#include <string>

#include <pb.h>

namespace uwb::golden {

// Compares two decoded nanopb structs of message type `desc` field by field (presence flags, oneof
// selectors, repeated counts, then each value; floats bit for bit). Returns "" when equal, otherwise
// the path of the first difference as field numbers, e.g. "1[0].2.2[3].5".
std::string CompareNanopb(const pb_msgdesc_t* desc, const void* a, const void* b);

// "" when no field of `desc` or of any message it contains is a callback field (so the structs are
// fixed-size); otherwise the path of the first callback field.
std::string FindCallbackField(const pb_msgdesc_t* desc);

}  // namespace uwb::golden
