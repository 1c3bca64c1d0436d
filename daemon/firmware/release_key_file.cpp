#include "daemon/firmware/release_key_file.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

namespace uwb {
namespace {

Result<std::string> ReadTrimmed(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status(StatusCode::kNotFound, "cannot read release key " + path + ": " + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  const size_t b = text.find_first_not_of(" \t\r\n");
  const size_t e = text.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? std::string() : text.substr(b, e - b + 1);
}

template <size_t N>
Result<std::array<uint8_t, N>> ReadHexKey(const std::string& path, const char* what) {
  Result<std::string> text = ReadTrimmed(path);
  if (!text.ok()) return text.status();
  std::array<uint8_t, N> out{};
  size_t len = 0;
  if (text->size() != 2 * N ||
      sodium_hex2bin(out.data(), out.size(), text->data(), text->size(), nullptr, &len, nullptr) != 0 || len != N) {
    return Status(StatusCode::kInvalidArgument, std::string(what) + " " + path + " is not " + std::to_string(2 * N) +
                                                    " hex digits (" + std::to_string(text->size()) + " characters)");
  }
  return out;
}

std::string Hex(const uint8_t* data, size_t n) {
  std::string out(2 * n + 1, '\0');
  sodium_bin2hex(out.data(), out.size(), data, n);
  out.pop_back();
  return out;
}

Status WriteNew(const std::string& path, const std::string& content, mode_t mode) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, mode);
  if (fd < 0) return Status(StatusCode::kUnavailable, "cannot create " + tmp + ": " + std::strerror(errno));
  bool ok = ::fchmod(fd, mode) == 0 &&
            ::write(fd, content.data(), content.size()) == static_cast<ssize_t>(content.size()) && ::fsync(fd) == 0;
  const int err = errno;
  ok = (::close(fd) == 0) && ok;
  // link() refuses an existing target, so a key that appeared meanwhile is not overwritten either.
  if (ok && ::link(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    return Status(e == EEXIST ? StatusCode::kAlreadyExists : StatusCode::kUnavailable,
                  path + (e == EEXIST ? " already exists" : ": " + std::string(std::strerror(e))));
  }
  ::unlink(tmp.c_str());
  if (!ok) return Status(StatusCode::kUnavailable, "cannot write " + path + ": " + std::strerror(err));
  return Status::Ok();
}

}  // namespace

Result<ota::ReleasePublicKey> ReadReleasePublicKey(const std::string& path) {
  return ReadHexKey<ota::kReleasePublicKeyBytes>(path, "release public key");
}

Result<ota::ReleaseSecretKey> ReadReleaseSecretKey(const std::string& path) {
  Result<ota::ReleaseSecretKey> key = ReadHexKey<ota::kReleaseSecretKeyBytes>(path, "release secret key");
  if (!key.ok()) return key;
  unsigned char seed[crypto_sign_SEEDBYTES];
  unsigned char pk[crypto_sign_PUBLICKEYBYTES];
  unsigned char sk[crypto_sign_SECRETKEYBYTES];
  crypto_sign_ed25519_sk_to_seed(seed, key->data());
  crypto_sign_seed_keypair(pk, sk, seed);
  const bool same = sodium_memcmp(sk, key->data(), sizeof sk) == 0;
  sodium_memzero(seed, sizeof seed);
  sodium_memzero(sk, sizeof sk);
  if (!same) {
    return Status(StatusCode::kInvalidArgument,
                  "release secret key " + path + " is inconsistent: its public half does not match its seed");
  }
  return key;
}

Status WriteReleaseKeyPair(const std::string& path, const ota::ReleasePublicKey& public_key,
                           const ota::ReleaseSecretKey& secret_key) {
  const std::string pub = path + ".pub";
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) return Status(StatusCode::kAlreadyExists, path + " already exists");
  if (::stat(pub.c_str(), &st) == 0) return Status(StatusCode::kAlreadyExists, pub + " already exists");
  std::string secret = Hex(secret_key.data(), secret_key.size()) + "\n";
  Status s = WriteNew(path, secret, 0600);
  sodium_memzero(secret.data(), secret.size());
  if (!s.ok()) return s;
  return WriteNew(pub, Hex(public_key.data(), public_key.size()) + "\n", 0644);
}

std::string KeyIdHex(const ota::KeyId& id) { return Hex(id.data(), id.size()); }

}  // namespace uwb
