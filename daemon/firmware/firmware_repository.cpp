#include "daemon/firmware/firmware_repository.h"

#include <dirent.h>
#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <set>

#include "daemon/app/state_dir.h"
#include "daemon/firmware/release_key_file.h"

namespace uwb {
namespace {

constexpr const char* kSuffix = ".uwbi";

Status Refused(const std::string& why) {
  return Status(StatusCode::kInvalidArgument, "firmware image refused: " + why);
}

std::string VersionText(const ota::FirmwareVersion& v) {
  std::array<char, 24> buf{};
  Result<size_t> n = ota::FormatVersion(v, buf);
  return n.ok() ? std::string(buf.data(), *n) : std::string("?");
}

std::string Revisions(const std::vector<uint16_t>& revs) {
  std::string out;
  for (uint16_t r : revs) out += (out.empty() ? "" : ", ") + std::to_string(r);
  return out.empty() ? "none" : out;
}

bool ReadAll(int fd, uint64_t offset, uint8_t* out, size_t n, size_t* got) {
  *got = 0;
  while (*got < n) {
    const ssize_t r = ::pread(fd, out + *got, n - *got, off_t(offset + *got));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return false;
    if (r == 0) break;
    *got += size_t(r);
  }
  return true;
}

void FsyncDir(const std::string& dir) {
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

std::vector<std::string> ListDir(const std::string& dir) {
  std::vector<std::string> out;
  if (DIR* d = ::opendir(dir.c_str())) {
    while (dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      if (name != "." && name != "..") out.push_back(name);
    }
    ::closedir(d);
  }
  return out;
}

}  // namespace

FirmwareRepository::FirmwareRepository(std::string dir, FirmwareRepositoryOptions options)
    : dir_(std::move(dir)), incoming_(dir_ + "/incoming"), options_(std::move(options)) {}

FirmwareRepository::~FirmwareRepository() {
  for (auto& [id, e] : index_) {
    if (e.fd >= 0) ::close(e.fd);
  }
}

Result<std::unique_ptr<FirmwareRepository>> FirmwareRepository::Open(const std::string& state_dir,
                                                                     FirmwareRepositoryOptions options, Store& store) {
  std::unique_ptr<FirmwareRepository> repo(new FirmwareRepository(state_dir + "/firmware", std::move(options)));
  std::string warning;
  if (Status s = EnsureStateDir(repo->dir_, &warning); !s.ok()) return s;
  if (Status s = EnsureStateDir(repo->incoming_, &warning); !s.ok()) return s;
  for (const std::string& name : ListDir(repo->incoming_)) ::unlink((repo->incoming_ + "/" + name).c_str());
  Result<std::vector<FirmwareImageRecord>> images = store.ListFirmwareImages();
  if (!images.ok()) return images.status();
  std::set<std::string> referenced;
  for (const FirmwareImageRecord& r : *images) {
    referenced.insert(r.file_name);
    if (Status s = repo->Index(r); !s.ok()) {
      spdlog::warn("firmware: image {} ({}) is listed but not served: {}", r.id, r.version, s.ToString());
    }
  }
  for (const std::string& name : ListDir(repo->dir_)) {
    if (name.size() > 5 && name.ends_with(kSuffix) && !referenced.contains(name)) {
      spdlog::info("firmware: removing {} (no image refers to it)", name);
      ::unlink((repo->dir_ + "/" + name).c_str());
    }
  }
  return repo;
}

Status FirmwareRepository::Index(const FirmwareImageRecord& r) {
  Entry e;
  e.image.id = uint32_t(r.id);
  e.image.size_bytes = uint32_t(ota::kImageHeaderBytes + r.payload_size);
  e.image.version = r.version;
  e.image.payload_sha256 = r.sha256;
  e.image.path = dir_ + "/" + r.file_name;
  e.fd = ::open(e.image.path.c_str(), O_RDONLY | O_CLOEXEC);
  if (e.fd < 0) return Status(StatusCode::kDataLoss, "cannot open " + e.image.path + ": " + std::strerror(errno));
  struct stat st {};
  size_t got = 0;
  if (::fstat(e.fd, &st) != 0 || uint64_t(st.st_size) != e.image.size_bytes ||
      !ReadAll(e.fd, 0, e.image.header.data(), e.image.header.size(), &got) || got != e.image.header.size()) {
    ::close(e.fd);
    return Status(StatusCode::kDataLoss, e.image.path + " is not the " + std::to_string(e.image.size_bytes) +
                                             " bytes the database lists");
  }
  std::lock_guard lock(mu_);
  index_[e.image.id] = std::move(e);
  return Status::Ok();
}

Result<ImageUpload> FirmwareRepository::StartUpload() const {
  return ImageUpload::Create(incoming_, options_.max_file_bytes);
}

Result<ota::ImageHeader> FirmwareRepository::Verify(const std::string& path, uint64_t size,
                                                    ota::Sha256* file_sha256) const {
  if (size > options_.max_file_bytes) {
    return Refused("the file is " + std::to_string(size) + " bytes, more than the " +
                   std::to_string(options_.max_file_bytes) + " allowed");
  }
  if (size < ota::kImageHeaderBytes) {
    return Refused("the file is " + std::to_string(size) + " bytes, shorter than the 160-byte header");
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return Status(StatusCode::kUnavailable, "cannot read the upload " + path + ": " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  ota::HeaderBytes header_bytes{};
  size_t got = 0;
  if (!ReadAll(fd, 0, header_bytes.data(), header_bytes.size(), &got) || got != header_bytes.size()) {
    return Status(StatusCode::kUnavailable, "cannot read the upload's header");
  }
  Result<ota::ImageHeader> header = ota::DecodeImageHeader(header_bytes);
  if (!header.ok()) return Refused(header.status().message());
  const ota::ImageHeader& h = *header;
  if (std::find(options_.hardware_revisions.begin(), options_.hardware_revisions.end(), h.hardware_revision) ==
      options_.hardware_revisions.end()) {
    return Refused("image is for another hardware revision: " + std::to_string(h.hardware_revision) +
                   ", this site's boards are " + Revisions(options_.hardware_revisions) +
                   " (setting ota_hardware_revisions)");
  }
  if (options_.trusted_keys.empty()) {
    return Refused("no trusted release keys configured (setting ota_release_keys)");
  }
  const Status checked = ota::CheckImageHeader(h, ota::ImageAcceptance{h.hardware_revision, 0}, options_.trusted_keys);
  if (!checked.ok()) {
    return Refused(std::string(checked.message()) + " (signer key id " + KeyIdHex(h.signer_key_id) + ")");
  }
  const uint64_t payload = size - ota::kImageHeaderBytes;
  if (payload < h.payload_size) {
    return Refused("truncated: the header says " + std::to_string(h.payload_size) + " payload bytes, the upload has " +
                   std::to_string(payload));
  }
  if (payload > h.payload_size) {
    return Refused(std::to_string(payload - h.payload_size) + " bytes after the payload (the header says " +
                   std::to_string(h.payload_size) + " payload bytes)");
  }
  ota::ImagePayloadHasher payload_hash, file_hash;
  file_hash.Update(header_bytes);
  std::vector<uint8_t> buf(64 * 1024);
  uint64_t offset = ota::kImageHeaderBytes;
  while (offset < size) {
    const size_t want = size_t(std::min<uint64_t>(buf.size(), size - offset));
    if (!ReadAll(fd, offset, buf.data(), want, &got) || got != want) {
      return Status(StatusCode::kUnavailable, "cannot read the upload's payload");
    }
    payload_hash.Update({buf.data(), got});
    file_hash.Update({buf.data(), got});
    offset += got;
  }
  if (payload_hash.Finish() != h.payload_sha256) {
    return Refused("payload SHA-256 does not match the header's (the payload was changed after signing, or corrupted)");
  }
  *file_sha256 = file_hash.Finish();
  return header;
}

Result<FirmwareImageRecord> FirmwareRepository::Add(Store& store, ImageUpload upload, const std::string& who) {
  ota::Sha256 file_sha{};
  Result<ota::ImageHeader> header = Verify(upload.path(), upload.size(), &file_sha);
  if (!header.ok()) return header.status();
  FirmwareImageRecord rec;
  rec.version = VersionText(header->version);
  rec.hardware_revision = header->hardware_revision;
  rec.security_version = header->security_version;
  rec.payload_size = header->payload_size;
  rec.sha256 = header->payload_sha256;
  rec.signer_key_id = header->signer_key_id;
  rec.file_name = HexEncode(file_sha.data(), file_sha.size()) + kSuffix;
  rec.uploaded_by = who;
  Result<std::vector<FirmwareImageRecord>> existing = store.ListFirmwareImages();
  if (!existing.ok()) return existing.status();
  for (const FirmwareImageRecord& e : *existing) {
    if (e.file_name == rec.file_name) {
      return Status(StatusCode::kAlreadyExists, "firmware image " + std::to_string(e.id) + " (" + e.version +
                                                    ") is this very file");
    }
  }
  const std::string final_path = dir_ + "/" + rec.file_name;
  const std::string tmp = upload.Release();
  if (::rename(tmp.c_str(), final_path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    return Status(StatusCode::kUnavailable, "cannot move the upload to " + final_path + ": " + std::strerror(err));
  }
  FsyncDir(dir_);
  Result<FirmwareImageRecord> added = store.AddFirmwareImage(rec);
  if (!added.ok()) {
    ::unlink(final_path.c_str());
    return added.status();
  }
  if (Status s = Index(*added); !s.ok()) spdlog::warn("firmware: image {} stored but not served: {}", added->id, s.ToString());
  spdlog::info("firmware: image {} version {} hw {} security {} ({} bytes) signed by {} uploaded by {}", added->id,
               added->version, added->hardware_revision, added->security_version, added->payload_size,
               KeyIdHex(added->signer_key_id), who);
  return added;
}

Result<std::vector<FirmwareImageRecord>> FirmwareRepository::List(Store& store) const {
  return store.ListFirmwareImages();
}

Result<FirmwareImageRecord> FirmwareRepository::Get(Store& store, int64_t id) const {
  return store.GetFirmwareImage(id);
}

Status FirmwareRepository::Delete(Store& store, int64_t id) {
  Result<FirmwareImageRecord> rec = store.GetFirmwareImage(id);
  if (!rec.ok()) return rec.status();
  std::function<bool(uint32_t)> in_use;
  {
    std::lock_guard lock(mu_);
    in_use = options_.in_use;
  }
  if (in_use && in_use(uint32_t(id))) {
    return Status(StatusCode::kFailedPrecondition,
                  "firmware image " + std::to_string(id) + " (" + rec->version + ") is used by a rollout");
  }
  if (Status s = store.DeleteFirmwareImage(id); !s.ok()) return s;
  {
    std::lock_guard lock(mu_);
    auto it = index_.find(uint32_t(id));
    if (it != index_.end()) {
      if (it->second.fd >= 0) ::close(it->second.fd);
      index_.erase(it);
    }
  }
  ::unlink((dir_ + "/" + rec->file_name).c_str());
  FsyncDir(dir_);
  spdlog::info("firmware: image {} ({}) deleted", id, rec->version);
  return Status::Ok();
}

std::optional<StoredImage> FirmwareRepository::FindImage(uint32_t id) const {
  std::lock_guard lock(mu_);
  auto it = index_.find(id);
  if (it == index_.end()) return std::nullopt;
  return it->second.image;
}

Result<size_t> FirmwareRepository::ReadImage(uint32_t id, uint32_t offset, std::span<uint8_t> out) const {
  std::lock_guard lock(mu_);
  auto it = index_.find(id);
  if (it == index_.end()) return Status(StatusCode::kNotFound, "no firmware image " + std::to_string(id));
  const Entry& e = it->second;
  if (offset >= e.image.size_bytes) return size_t{0};
  const size_t want = std::min<size_t>(out.size(), e.image.size_bytes - offset);
  size_t got = 0;
  if (!ReadAll(e.fd, offset, out.data(), want, &got)) {
    return Status(StatusCode::kUnavailable, "reading " + e.image.path + ": " + std::strerror(errno));
  }
  return got;
}

}  // namespace uwb
