// FirmwareRepository against a real SQLite file and a real state directory.
#include "daemon/firmware/firmware_repository.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "daemon/firmware/firmware_test_util.h"
#include "daemon/store/store_test_util.h"

namespace uwb {
namespace {

using firmware_test::Image;
using firmware_test::Payload;
using firmware_test::ReleaseKey;
namespace fs = std::filesystem;

class FirmwareRepositoryTest : public ::testing::Test {
 protected:
  void SetUp() override { Open(); }
  void Open() {
    repo_.reset();
    store_.reset();
    auto s = Store::Open(dir_.File("uwbd.db"));
    ASSERT_TRUE(s.ok()) << s.status().ToString();
    store_ = std::move(s).value();
    FirmwareRepositoryOptions o;
    o.trusted_keys = {key_.pub};
    o.hardware_revisions = {1, 3};
    o.in_use = [this](uint32_t id) { return id == in_use_; };
    auto r = FirmwareRepository::Open(dir_.File("state"), std::move(o), *store_);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    repo_ = std::move(r).value();
  }
  Result<FirmwareImageRecord> Upload(const std::vector<uint8_t>& bytes) {
    Result<ImageUpload> up = repo_->StartUpload();
    if (!up.ok()) return up.status();
    // In pieces, as the HTTP route writes it.
    for (size_t off = 0; off < bytes.size(); off += 777) {
      const size_t n = std::min<size_t>(777, bytes.size() - off);
      if (Status s = up->Append({bytes.data() + off, n}); !s.ok()) return s;
    }
    if (Status s = up->Finish(); !s.ok()) return s;
    return repo_->Add(*store_, std::move(up).value(), "token:t1(ci)");
  }
  // Files in firmware/ (blobs) and firmware/incoming/ (uploads), and rows.
  size_t Blobs() const {
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(dir_.File("state/firmware"))) n += e.path().extension() == ".uwbi";
    return n;
  }
  size_t Incoming() const {
    return size_t(std::distance(fs::directory_iterator(dir_.File("state/firmware/incoming")), fs::directory_iterator()));
  }
  void ExpectNothingStored() {
    EXPECT_EQ(Blobs(), 0u);
    EXPECT_EQ(Incoming(), 0u);
    auto list = repo_->List(*store_);
    ASSERT_TRUE(list.ok());
    EXPECT_TRUE(list->empty());
  }
  void ExpectRefused(const std::vector<uint8_t>& bytes, const std::string& why) {
    Result<FirmwareImageRecord> r = Upload(bytes);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << r.status().ToString();
    EXPECT_NE(std::string(r.status().message()).find(why), std::string::npos) << r.status().message();
    ExpectNothingStored();
  }

  testing_util::TempDir dir_;
  ReleaseKey key_;
  uint32_t in_use_ = 0;
  std::unique_ptr<Store> store_;
  std::unique_ptr<FirmwareRepository> repo_;
};

TEST_F(FirmwareRepositoryTest, StoresAGoodImageAndServesItsBytes) {
  const std::vector<uint8_t> payload = Payload(5000);
  const std::vector<uint8_t> file = Image(key_, payload, 3, {2, 0, 7}, 4);
  Result<FirmwareImageRecord> r = Upload(file);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->id, 1);
  EXPECT_EQ(r->version, "2.0.7");
  EXPECT_EQ(r->hardware_revision, 3);
  EXPECT_EQ(r->security_version, 4u);
  EXPECT_EQ(r->payload_size, 5000u);
  EXPECT_EQ(r->signer_key_id, ota::ReleaseKeyId(key_.pub));
  EXPECT_EQ(r->uploaded_by, "token:t1(ci)");
  EXPECT_TRUE(r->file_name.ends_with(".uwbi"));
  EXPECT_EQ(r->file_name.size(), 64u + 5u);
  EXPECT_EQ(Blobs(), 1u);
  EXPECT_EQ(Incoming(), 0u);
  EXPECT_EQ(fs::file_size(dir_.File("state/firmware/" + r->file_name)), file.size());

  std::optional<StoredImage> img = repo_->FindImage(1);
  ASSERT_TRUE(img);
  EXPECT_EQ(img->size_bytes, file.size());
  EXPECT_TRUE(std::equal(img->header.begin(), img->header.end(), file.begin()));
  std::vector<uint8_t> buf(1024);
  Result<size_t> n = repo_->ReadImage(1, uint32_t(file.size() - 100), buf);
  ASSERT_TRUE(n.ok());
  EXPECT_EQ(*n, 100u);
  EXPECT_TRUE(std::equal(buf.begin(), buf.begin() + 100, file.end() - 100));

  // The same file again names the image it already is; nothing new is kept.
  Result<FirmwareImageRecord> again = Upload(file);
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(Blobs(), 1u);
  EXPECT_EQ(Incoming(), 0u);
}

TEST_F(FirmwareRepositoryTest, RefusesAWrongSignature) {
  std::vector<uint8_t> file = Image(key_, Payload(3000));
  file[96 + 10] ^= 0x40;  // a signature byte
  ExpectRefused(file, "image signature does not verify");
}

TEST_F(FirmwareRepositoryTest, RefusesAnUntrustedSigner) {
  ReleaseKey other;
  ExpectRefused(Image(other, Payload(3000)), "image signer is not a trusted release key");
}

TEST_F(FirmwareRepositoryTest, RefusesAnotherHardwareRevision) {
  ExpectRefused(Image(key_, Payload(3000), 2), "hardware revision: 2, this site's boards are 1, 3");
}

TEST_F(FirmwareRepositoryTest, RefusesATruncatedUpload) {
  std::vector<uint8_t> file = Image(key_, Payload(3000));
  ASSERT_FALSE(file.empty());
  file.pop_back();  // (not resize(size - 1): GCC 12 under ASan warns about a huge memset)
  ExpectRefused(file, "truncated: the header says 3000 payload bytes, the upload has 2999");
  ExpectRefused(std::vector<uint8_t>(file.begin(), file.begin() + 100), "shorter than the 160-byte header");
}

TEST_F(FirmwareRepositoryTest, RefusesAPayloadWhoseHashDoesNotMatch) {
  std::vector<uint8_t> file = Image(key_, Payload(3000));
  file[160 + 1234] ^= 1;
  ExpectRefused(file, "payload SHA-256 does not match");
}

TEST_F(FirmwareRepositoryTest, RefusesExtraBytesAndGarbage) {
  std::vector<uint8_t> file = Image(key_, Payload(3000));
  file.push_back(0);
  ExpectRefused(file, "1 bytes after the payload");
  ExpectRefused(Payload(4000), "bad magic");
}

TEST_F(FirmwareRepositoryTest, RefusesAnOversizeUpload) {
  Result<ImageUpload> up = repo_->StartUpload();
  ASSERT_TRUE(up.ok());
  const std::vector<uint8_t> mib(1 << 20, 0xA5);
  Status last = Status::Ok();
  for (int i = 0; i < 17 && last.ok(); ++i) last = up->Append(mib);
  EXPECT_EQ(last.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(std::string(last.message()).find("larger than 16777376 bytes"), std::string::npos) << last.message();
  EXPECT_EQ(Incoming(), 1u);
  up = Status(StatusCode::kResourceExhausted, "dropped");  // the handler drops the refused upload
  ExpectNothingStored();
}

TEST_F(FirmwareRepositoryTest, DeletesAndRefusesWhileInUse) {
  ASSERT_TRUE(Upload(Image(key_, Payload(2000, 1))).ok());
  ASSERT_TRUE(Upload(Image(key_, Payload(2000, 2), 1, {1, 2, 4})).ok());
  EXPECT_EQ(Blobs(), 2u);
  in_use_ = 2;
  Status refused = repo_->Delete(*store_, 2);
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(std::string(refused.message()).find("used by a rollout"), std::string::npos);
  EXPECT_TRUE(repo_->FindImage(2));
  EXPECT_EQ(Blobs(), 2u);

  // The rollout engine replaces the predicate later (set_in_use).
  repo_->set_in_use([](uint32_t id) { return id == 1; });
  EXPECT_EQ(repo_->Delete(*store_, 1).code(), StatusCode::kFailedPrecondition);
  repo_->set_in_use({});
  ASSERT_TRUE(repo_->Delete(*store_, 1).ok());
  EXPECT_FALSE(repo_->FindImage(1));
  EXPECT_EQ(Blobs(), 1u);
  EXPECT_EQ(repo_->Get(*store_, 1).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(repo_->Delete(*store_, 1).code(), StatusCode::kNotFound);
  auto list = repo_->List(*store_);
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ(list->front().id, 2);
}

TEST_F(FirmwareRepositoryTest, SurvivesReopenAndCleansLeftovers) {
  const std::vector<uint8_t> file = Image(key_, Payload(2500));
  ASSERT_TRUE(Upload(file).ok());
  // A crash mid-upload and a blob without a row (crash between rename and insert).
  { std::ofstream(dir_.File("state/firmware/incoming/upload-abc123")) << "partial"; }
  { std::ofstream(dir_.File("state/firmware/" + std::string(64, 'e') + ".uwbi")) << "orphan"; }
  Open();
  EXPECT_EQ(Incoming(), 0u);
  EXPECT_EQ(Blobs(), 1u);
  auto list = repo_->List(*store_);
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ(list->front().version, "1.2.3");
  std::optional<StoredImage> img = repo_->FindImage(uint32_t(list->front().id));
  ASSERT_TRUE(img);
  EXPECT_EQ(img->size_bytes, file.size());
  // Ids are never reused.
  ASSERT_TRUE(repo_->Delete(*store_, 1).ok());
  auto next = Upload(Image(key_, Payload(100, 9)));
  ASSERT_TRUE(next.ok());
  EXPECT_EQ(next->id, 2);
}

TEST_F(FirmwareRepositoryTest, NoTrustedKeysRefusesEverything) {
  repo_.reset();
  FirmwareRepositoryOptions o;
  auto r = FirmwareRepository::Open(dir_.File("state"), std::move(o), *store_);
  ASSERT_TRUE(r.ok());
  repo_ = std::move(r).value();
  ExpectRefused(Image(key_, Payload(100)), "no trusted release keys configured");
}

}  // namespace
}  // namespace uwb
