// NpbEnumValue: the number a nanopb-decoded enum field holds, read without an enum-typed load.
//
// proto3 enums are open: nanopb stores whatever varint the sender wrote into the C enum's storage,
// also values that name no enumerator (a newer gateway, a corrupted record, an attacker). In C++,
// loading an enum object whose value lies outside the enum's range is undefined behaviour (UBSan:
// "load of value 49151, which is not a valid value for type 'uwb_v1_DataRate'"; found by
// fuzz/config_push_fuzz.cpp), so code that judges decoded input switches on NpbEnumValue(field)
// instead of the field. Pure, no heap; usable on the board.
#pragma once

#include <cstdint>
#include <cstring>
#include <type_traits>

namespace uwb {

template <typename E>
int64_t NpbEnumValue(const E& field) {
  static_assert(std::is_enum_v<E>, "NpbEnumValue reads nanopb enum fields");
  std::underlying_type_t<E> v;
  std::memcpy(&v, &field, sizeof v);
  return static_cast<int64_t>(v);
}

}  // namespace uwb
