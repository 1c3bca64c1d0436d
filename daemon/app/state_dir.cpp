#include "daemon/app/state_dir.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/protocol/protocol_init.h"

namespace uwb {
namespace {

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

// Writes `content` to `path` atomically (tmp + fsync + rename + fsync dir) with `mode`.
bool WriteFileAtomic(const std::string& dir, const std::string& name, const std::string& content, mode_t mode,
                     std::string* error) {
  const std::string path = dir + "/" + name;
  const std::string tmp = path + ".tmp";
  ::unlink(tmp.c_str());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) {
    *error = Errno("create " + tmp);
    return false;
  }
  bool ok = ::fchmod(fd, mode) == 0;  // independent of the umask
  size_t off = 0;
  while (ok && off < content.size()) {
    const ssize_t n = ::write(fd, content.data() + off, content.size() - off);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) off += static_cast<size_t>(n);
  }
  ok = ok && ::fsync(fd) == 0;
  if (!ok) *error = Errno("write " + tmp);
  ::close(fd);
  if (ok && ::rename(tmp.c_str(), path.c_str()) != 0) {
    *error = Errno("rename " + tmp);
    ok = false;
  }
  if (!ok) {
    ::unlink(tmp.c_str());
    return false;
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return true;
}

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::stringstream s;
  s << in.rdbuf();
  *out = s.str();
  return true;
}

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

std::string HexEncode(const uint8_t* data, size_t n) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  s.reserve(2 * n);
  for (size_t i = 0; i < n; ++i) {
    s += kDigits[data[i] >> 4];
    s += kDigits[data[i] & 0xf];
  }
  return s;
}

bool HexDecode(std::string_view hex, uint8_t* data, size_t n) {
  if (hex.size() != 2 * n) return false;
  auto nibble = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  for (size_t i = 0; i < n; ++i) {
    const int hi = nibble(hex[2 * i]);
    const int lo = nibble(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) return false;
    data[i] = static_cast<uint8_t>(hi << 4 | lo);
  }
  return true;
}

bool EnsureStateDir(const std::string& dir, std::string* error, std::string* warning) {
  warning->clear();
  struct stat st {};
  if (::stat(dir.c_str(), &st) == 0) {
    if (!S_ISDIR(st.st_mode)) {
      *error = dir + ": exists and is not a directory";
      return false;
    }
    if ((st.st_mode & 077) != 0) {
      *warning = dir + ": state directory is accessible to group/others (mode " +
                 std::to_string((st.st_mode >> 6) & 7) + std::to_string((st.st_mode >> 3) & 7) +
                 std::to_string(st.st_mode & 7) + "); 0700 recommended";
    }
    return true;
  }
  std::error_code ec;
  const std::filesystem::path p(dir);
  if (p.has_parent_path() && !p.parent_path().empty()) std::filesystem::create_directories(p.parent_path(), ec);
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) {
    *error = Errno("create state directory " + dir);
    return false;
  }
  if (::chmod(dir.c_str(), 0700) != 0) {
    *error = Errno("chmod 0700 " + dir);
    return false;
  }
  return true;
}

bool LoadOrCreateGatewayKey(const std::string& dir, KeyPair* key, bool* created, std::string* error) {
  if (!ProtocolInit().ok()) {
    *error = "libsodium initialisation failed";
    return false;
  }
  const std::string key_path = dir + "/gateway.key";
  const std::string pub_path = dir + "/gateway.pub";
  *created = false;
  struct stat st {};
  if (::stat(key_path.c_str(), &st) == 0) {
    std::string text;
    if (!ReadFile(key_path, &text)) {
      *error = Errno("read " + key_path);
      return false;
    }
    if (!HexDecode(Trim(text), key->secret_key.data(), key->secret_key.size())) {
      *error = key_path + ": malformed (expected 64 hex digits)";
      return false;
    }
    if (crypto_scalarmult_base(key->public_key.data(), key->secret_key.data()) != 0) {
      *error = key_path + ": not a usable X25519 secret key";
      return false;
    }
  } else if (errno == ENOENT) {
    if (!GenerateKeyPair(key).ok()) {
      *error = "cannot generate the gateway key pair";
      return false;
    }
    if (!WriteFileAtomic(dir, "gateway.key", HexEncode(key->secret_key.data(), key->secret_key.size()) + "\n",
                         0600, error)) {
      return false;
    }
    *created = true;
  } else {
    *error = Errno("stat " + key_path);
    return false;
  }
  const std::string pub = HexEncode(key->public_key.data(), key->public_key.size()) + "\n";
  std::string existing;
  if (!ReadFile(pub_path, &existing) || existing != pub) {
    if (!WriteFileAtomic(dir, "gateway.pub", pub, 0644, error)) return false;
  }
  return true;
}

}  // namespace uwb
