// Reading and writing the golden vector files of tests/protocol/golden/. Test-only code.
//
// <name>.hex   '#' comment lines, then the bytes as lower-case hex, 32 bytes per line.
// sealed_*.txt '#' comment lines, then `key = value` lines; values are hex.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

namespace uwb::golden {

std::string ToHex(std::span<const uint8_t> bytes);
// False on an odd number of digits or a non-hex character (whitespace is skipped).
bool FromHex(const std::string& hex, std::vector<uint8_t>* out);

// Big-endian hex of a u64, 16 digits.
std::string U64Hex(uint64_t v);

bool WriteHexFile(const std::string& path, const std::string& comment,
                  std::span<const uint8_t> bytes);
bool ReadHexFile(const std::string& path, std::vector<uint8_t>* out);

bool WriteKeyValueFile(const std::string& path, const std::string& comment,
                       const std::vector<std::pair<std::string, std::string>>& entries);
bool ReadKeyValueFile(const std::string& path, std::map<std::string, std::string>* out);

}  // namespace uwb::golden
