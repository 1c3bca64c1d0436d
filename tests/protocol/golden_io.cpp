#include "tests/protocol/golden_io.h"

#include <cctype>
#include <fstream>
#include <sstream>

namespace uwb::golden {

std::string ToHex(std::span<const uint8_t> bytes) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  s.reserve(bytes.size() * 2);
  for (uint8_t b : bytes) {
    s.push_back(kHex[b >> 4]);
    s.push_back(kHex[b & 0x0F]);
  }
  return s;
}

bool FromHex(const std::string& hex, std::vector<uint8_t>* out) {
  out->clear();
  int nibble = -1;
  for (char c : hex) {
    if (std::isspace(static_cast<unsigned char>(c))) continue;
    int v;
    if (c >= '0' && c <= '9') v = c - '0';
    else if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
    else return false;
    if (nibble < 0) {
      nibble = v;
    } else {
      out->push_back(static_cast<uint8_t>(nibble << 4 | v));
      nibble = -1;
    }
  }
  return nibble < 0;
}

std::string U64Hex(uint64_t v) {
  uint8_t be[8];
  for (int i = 0; i < 8; ++i) be[i] = static_cast<uint8_t>(v >> (56 - 8 * i));
  return ToHex(be);
}

static void WriteComment(std::ofstream& f, const std::string& comment) {
  std::istringstream lines(comment);
  std::string line;
  while (std::getline(lines, line)) f << "# " << line << "\n";
}

bool WriteHexFile(const std::string& path, const std::string& comment,
                  std::span<const uint8_t> bytes) {
  std::ofstream f(path, std::ios::trunc);
  if (!f) return false;
  WriteComment(f, comment);
  for (size_t i = 0; i < bytes.size(); i += 32) {
    f << ToHex(bytes.subspan(i, std::min<size_t>(32, bytes.size() - i))) << "\n";
  }
  return static_cast<bool>(f);
}

bool ReadHexFile(const std::string& path, std::vector<uint8_t>* out) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line, hex;
  while (std::getline(f, line)) {
    if (!line.empty() && line[0] == '#') continue;
    hex += line;
  }
  return FromHex(hex, out);
}

bool WriteKeyValueFile(const std::string& path, const std::string& comment,
                       const std::vector<std::pair<std::string, std::string>>& entries) {
  std::ofstream f(path, std::ios::trunc);
  if (!f) return false;
  WriteComment(f, comment);
  for (const auto& [k, v] : entries) f << k << " = " << v << "\n";
  return static_cast<bool>(f);
}

bool ReadKeyValueFile(const std::string& path, std::map<std::string, std::string>* out) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    const size_t eq = line.find(" = ");
    if (eq == std::string::npos) return false;
    (*out)[line.substr(0, eq)] = line.substr(eq + 3);
  }
  return true;
}

}  // namespace uwb::golden
