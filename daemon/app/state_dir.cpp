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

// kUnavailable "<what>: <strerror(errno)>": the OS refused a file operation.
Status Errno(const std::string& what) { return Status(StatusCode::kUnavailable, what + ": " + std::strerror(errno)); }

// Writes `content` to `path` atomically (tmp + fsync + rename + fsync dir) with `mode`.
Status WriteFileAtomic(const std::string& dir, const std::string& name, const std::string& content, mode_t mode) {
  const std::string path = dir + "/" + name;
  const std::string tmp = path + ".tmp";
  ::unlink(tmp.c_str());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) return Errno("create " + tmp);
  bool ok = ::fchmod(fd, mode) == 0;  // independent of the umask
  size_t off = 0;
  while (ok && off < content.size()) {
    const ssize_t n = ::write(fd, content.data() + off, content.size() - off);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) off += static_cast<size_t>(n);
  }
  ok = ok && ::fsync(fd) == 0;
  Status failed = ok ? Status::Ok() : Errno("write " + tmp);
  ::close(fd);
  if (ok && ::rename(tmp.c_str(), path.c_str()) != 0) failed = Errno("rename " + tmp);
  if (!failed.ok()) {
    ::unlink(tmp.c_str());
    return failed;
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
  return Status::Ok();
}

bool ReadFile(const std::string& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::stringstream s;
  s << in.rdbuf();
  *out = s.str();
  return true;
}

// "644" for the permission bits of `mode`.
std::string ModeText(mode_t mode) {
  return std::to_string((mode >> 6) & 7) + std::to_string((mode >> 3) & 7) + std::to_string(mode & 7);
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

Status EnsureStateDir(const std::string& dir, std::string* warning) {
  warning->clear();
  struct stat st {};
  if (::stat(dir.c_str(), &st) == 0) {
    if (!S_ISDIR(st.st_mode)) return Status(StatusCode::kFailedPrecondition, dir + ": exists and is not a directory");
    if ((st.st_mode & 077) != 0) {
      *warning = dir + ": state directory is accessible to group/others (mode " + ModeText(st.st_mode) +
                 "); 0700 recommended";
    }
    return Status::Ok();
  }
  std::error_code ec;
  const std::filesystem::path p(dir);
  if (p.has_parent_path() && !p.parent_path().empty()) std::filesystem::create_directories(p.parent_path(), ec);
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) return Errno("create state directory " + dir);
  if (::chmod(dir.c_str(), 0700) != 0) return Errno("chmod 0700 " + dir);
  return Status::Ok();
}

Status LoadOrCreateGatewayKey(const std::string& dir, const GatewayKeyPolicy& policy, KeyPair* key,
                              GatewayKeyOutcome* outcome) {
  if (!ProtocolInit().ok()) return Status(StatusCode::kInternal, "libsodium initialisation failed");
  const std::string key_path = dir + "/gateway.key";
  const std::string pub_path = dir + "/gateway.pub";
  *outcome = GatewayKeyOutcome{};
  struct stat st {};
  if (::stat(key_path.c_str(), &st) == 0) {
    if ((st.st_mode & 077) != 0) {
      outcome->warnings.push_back(key_path + ": the gateway's secret key is accessible to group/others (mode " +
                                  ModeText(st.st_mode) + "); run chmod 0600 " + key_path);
    }
    std::string text;
    if (!ReadFile(key_path, &text)) return Errno("read " + key_path);
    if (!HexDecode(Trim(text), key->secret_key.data(), key->secret_key.size())) {
      return Status(StatusCode::kDataLoss, key_path + ": malformed (expected 64 hex digits)");
    }
    if (crypto_scalarmult_base(key->public_key.data(), key->secret_key.data()) != 0) {
      return Status(StatusCode::kDataLoss, key_path + ": not a usable X25519 secret key");
    }
  } else if (errno == ENOENT) {
    int64_t approved = 0;
    if (policy.count_approved_boards) {
      const Result<int64_t> counted = policy.count_approved_boards();
      if (!counted.ok()) {
        return Status(counted.status().code(),
                      key_path + " is missing and the database cannot be read to tell whether boards depend on it: " +
                          counted.status().ToString());
      }
      approved = *counted;
    }
    if (approved > 0) {
      const std::string boards = std::to_string(approved) + " approved board" + (approved == 1 ? "" : "s");
      if (!policy.allow_new_key) {
        std::string old_pub;
        if (!ReadFile(pub_path, &old_pub)) old_pub.clear();  // only makes the message more helpful
        return Status(StatusCode::kFailedPrecondition, key_path + " is missing, but the database lists " + boards +
                 " that only accept this gateway's key; a new key would lock them all out. Restore " + key_path +
                 " from a backup (64 hex digits, mode 0600" +
                 (Trim(old_pub).empty() ? std::string() : "; its public key is " + Trim(old_pub) + " in " + pub_path) +
                 "), or start once with --new-gateway-key to make a new key and then re-provision every board "
                 "with the new gateway.pub (see docs/operations.md, \"Gateway key\")");
      }
      outcome->warnings.push_back("--new-gateway-key: " + key_path + " was missing; creating a new key. " + boards +
                                  (approved == 1 ? " holds" : " hold") +
                                  " the old public key and stay locked out until each is re-provisioned with the new " +
                                  pub_path);
    }
    if (!GenerateKeyPair(key).ok()) return Status(StatusCode::kInternal, "cannot generate the gateway key pair");
    if (Status w = WriteFileAtomic(dir, "gateway.key",
                                   HexEncode(key->secret_key.data(), key->secret_key.size()) + "\n", 0600);
        !w.ok()) {
      return w;
    }
    outcome->created = true;
  } else {
    return Errno("stat " + key_path);
  }
  const std::string pub = HexEncode(key->public_key.data(), key->public_key.size()) + "\n";
  std::string existing;
  if (!ReadFile(pub_path, &existing) || existing != pub) {
    if (Status w = WriteFileAtomic(dir, "gateway.pub", pub, 0644); !w.ok()) return w;
  }
  return Status::Ok();
}

}  // namespace uwb
