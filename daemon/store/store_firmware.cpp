// Store: firmware image metadata (table firmware_images, migration 8).
#include <algorithm>

#include "daemon/store/sqlite_db.h"
#include "daemon/store/store.h"
#include "daemon/store/store_internal.h"

namespace uwb {

using store_internal::Guard;

namespace {

constexpr const char* kColumns =
    "id, version, hardware_revision, security_version, payload_size, sha256, signer_key_id, file_name,"
    " uploaded_at_ms, uploaded_by";

FirmwareImageRecord ReadImage(Statement& s) {
  FirmwareImageRecord r;
  r.id = s.Int(0);
  r.version = s.Text(1);
  r.hardware_revision = static_cast<uint16_t>(s.Int(2));
  r.security_version = static_cast<uint32_t>(s.Int(3));
  r.payload_size = static_cast<uint32_t>(s.Int(4));
  const std::vector<uint8_t> sha = s.Blob(5);
  const std::vector<uint8_t> key = s.Blob(6);
  std::copy_n(sha.begin(), std::min(sha.size(), r.sha256.size()), r.sha256.begin());
  std::copy_n(key.begin(), std::min(key.size(), r.signer_key_id.size()), r.signer_key_id.begin());
  r.file_name = s.Text(7);
  r.uploaded_at_ms = s.Int(8);
  r.uploaded_by = s.Text(9);
  return r;
}

}  // namespace

Result<FirmwareImageRecord> Store::AddFirmwareImage(const FirmwareImageRecord& image) {
  if (image.version.empty() || image.file_name.empty()) {
    return Status(StatusCode::kInvalidArgument, "firmware image: version and file name are required");
  }
  return Guard("add firmware image " + image.file_name, [&]() -> Result<FirmwareImageRecord> {
    Transaction txn(*db_, Durability::kFull);
    {
      auto q = db_->Prepare("SELECT id FROM firmware_images WHERE file_name = ?1");
      q->Bind(1, image.file_name);
      if (q->Step()) {
        return Status(StatusCode::kAlreadyExists,
                      "firmware file " + image.file_name + " is already image " + std::to_string(q->Int(0)));
      }
    }
    FirmwareImageRecord r = image;
    if (r.uploaded_at_ms == 0) r.uploaded_at_ms = Now();
    auto s = db_->Prepare(
        "INSERT INTO firmware_images(version, hardware_revision, security_version, payload_size, sha256,"
        " signer_key_id, file_name, uploaded_at_ms, uploaded_by) VALUES(?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)");
    s->Bind(1, r.version);
    s->Bind(2, int64_t{r.hardware_revision});
    s->Bind(3, int64_t{r.security_version});
    s->Bind(4, int64_t{r.payload_size});
    s->BindBlob(5, r.sha256);
    s->BindBlob(6, r.signer_key_id);
    s->Bind(7, r.file_name);
    s->Bind(8, r.uploaded_at_ms);
    s->Bind(9, r.uploaded_by);
    s->Run();
    r.id = db_->LastInsertRowid();
    txn.Commit();
    return r;
  });
}

Result<std::vector<FirmwareImageRecord>> Store::ListFirmwareImages() {
  return Guard("list firmware images", [&]() -> Result<std::vector<FirmwareImageRecord>> {
    auto s = db_->Prepare(std::string("SELECT ") + kColumns + " FROM firmware_images ORDER BY id");
    std::vector<FirmwareImageRecord> out;
    while (s->Step()) out.push_back(ReadImage(*s));
    return out;
  });
}

Result<FirmwareImageRecord> Store::GetFirmwareImage(int64_t id) {
  return Guard("get firmware image " + std::to_string(id), [&]() -> Result<FirmwareImageRecord> {
    auto s = db_->Prepare(std::string("SELECT ") + kColumns + " FROM firmware_images WHERE id = ?1");
    s->Bind(1, id);
    if (!s->Step()) return Status(StatusCode::kNotFound, "no firmware image " + std::to_string(id));
    return ReadImage(*s);
  });
}

Status Store::DeleteFirmwareImage(int64_t id) {
  return Guard("delete firmware image " + std::to_string(id), [&]() -> Status {
    Transaction txn(*db_, Durability::kFull);
    auto s = db_->Prepare("DELETE FROM firmware_images WHERE id = ?1");
    s->Bind(1, id);
    s->Run();
    if (db_->Changes() == 0) return {StatusCode::kNotFound, "no firmware image " + std::to_string(id)};
    txn.Commit();
    return Status::Ok();
  });
}

}  // namespace uwb
