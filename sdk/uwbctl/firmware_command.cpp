// `uwbctl firmware keygen|sign|upload|list|delete` (issue 14): release keys and signed images
// (offline, libsodium through core/ota), and the gateway's firmware repository (FirmwareService).
// Formats: docs/formats.md, "Firmware image" and "Release key files".
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "core/ota/firmware_image.h"
#include "core/protocol/protocol_init.h"
#include "daemon/firmware/image_signing.h"
#include "daemon/firmware/release_key_file.h"
#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;
constexpr int kExitBadInput = 2;
constexpr int kExitOutput = 3;

struct FirmwareArgs {
  ApiCliOptions api;
  std::string key, version, in, out, file;
  uint32_t hardware_revision = 1;
  uint32_t security_version = 0;
  uint32_t id = 0;
};

int Fail(const std::string& what, int code) {
  std::cerr << "uwbctl: " << what << "\n";
  return code;
}

bool ReadBinary(const std::string& path, std::vector<uint8_t>* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return !in.bad();
}

void PrintImages(const std::vector<const api::FirmwareImage*>& images) {
  std::vector<std::vector<std::string>> rows;
  for (const api::FirmwareImage* i : images) {
    rows.push_back({std::to_string(i->id()), i->version(), std::to_string(i->hardware_revision()),
                    std::to_string(i->security_version()), std::to_string(i->payload_size()), i->signer_key_id(),
                    i->sha256().substr(0, 16), i->uploaded_by()});
  }
  PrintTable({"ID", "VERSION", "HW", "SECURITY", "PAYLOAD_BYTES", "SIGNER", "SHA256", "UPLOADED_BY"}, rows);
}

int Keygen(const FirmwareArgs& a) {
  if (!ProtocolInit().ok()) return Fail("libsodium cannot initialise", kExitServer);
  ota::ReleasePublicKey pub{};
  ota::ReleaseSecretKey secret{};
  if (Status s = ota::GenerateReleaseKey(&pub, &secret); !s.ok()) return Fail(s.ToString(), kExitServer);
  Status s = WriteReleaseKeyPair(a.out, pub, secret);
  secret.fill(0);
  if (!s.ok()) return Fail("firmware keygen: " + std::string(s.message()), kExitOutput);
  std::cout << "release key " << KeyIdHex(ota::ReleaseKeyId(pub)) << ": secret " << a.out << " (mode 0600), public "
            << a.out << ".pub (give it to uwbd as ota_release_keys and to boards when provisioning)\n";
  return 0;
}

int Sign(const FirmwareArgs& a) {
  if (!ProtocolInit().ok()) return Fail("libsodium cannot initialise", kExitServer);
  Result<ota::FirmwareVersion> version = ota::ParseVersion(a.version.data(), a.version.size());
  if (!version.ok()) return Fail("--version '" + a.version + "' is not MAJOR.MINOR.PATCH", kExitBadInput);
  if (a.hardware_revision > 65535) return Fail("--hardware-revision: outside 0..65535", kExitBadInput);
  Result<ota::ReleaseSecretKey> key = ReadReleaseSecretKey(a.key);
  if (!key.ok()) return Fail("--key: " + std::string(key.status().message()), kExitBadInput);
  std::vector<uint8_t> payload;
  if (!ReadBinary(a.in, &payload)) return Fail("cannot read " + a.in, kExitBadInput);
  Result<std::vector<uint8_t>> image =
      SignImage(payload, ImageSigningParams{*version, uint16_t(a.hardware_revision), a.security_version}, *key);
  if (!image.ok()) return Fail(a.in + ": " + std::string(image.status().message()), kExitBadInput);
  const std::string tmp = a.out + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(image->data()), std::streamsize(image->size()));
    if (!out.flush()) return Fail("cannot write " + tmp, kExitOutput);
  }
  if (std::rename(tmp.c_str(), a.out.c_str()) != 0) return Fail("cannot write " + a.out, kExitOutput);
  std::cout << a.out << ": version " << a.version << ", hardware revision " << a.hardware_revision
            << ", security version " << a.security_version << ", " << payload.size() << " payload bytes, signed by "
            << KeyIdHex(ota::ReleaseKeyId(ota::ReleasePublicKeyOf(*key))) << "\n";
  return 0;
}

int Upload(const FirmwareArgs& a) {
  std::ifstream in(a.file, std::ios::binary);
  if (!in) return Fail("cannot read " + a.file, kExitBadInput);
  int code = 0;
  auto c = ConnectClient(a.api, &code);
  if (!c) return code;
  auto ctx = c->NewContext(true);
  ctx->set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(a.api.timeout_ms) +
                    std::chrono::seconds(60));
  api::FirmwareImage res;
  std::unique_ptr<grpc::ClientWriter<api::UploadFirmwareChunk>> writer = c->firmware().UploadFirmware(ctx.get(), &res);
  api::UploadFirmwareChunk chunk;
  std::vector<char> buf(256 * 1024);
  while (in) {
    in.read(buf.data(), std::streamsize(buf.size()));
    const std::streamsize n = in.gcount();
    if (n <= 0) break;
    chunk.set_data(buf.data(), size_t(n));
    if (!writer->Write(chunk)) break;  // the server ended the call: Finish says why
  }
  writer->WritesDone();
  if ((code = ReportStatus("firmware upload " + a.file, writer->Finish())) != 0) return code;
  if (a.api.json) {
    PrintJson(res);
    return 0;
  }
  PrintImages({&res});
  return 0;
}

}  // namespace

void AddFirmwareCommand(CLI::App& app, int* exit_code) {
  auto a = std::make_shared<FirmwareArgs>();
  CLI::App* cmd = app.add_subcommand("firmware", "Release keys, signed firmware images and the gateway's repository");
  cmd->require_subcommand(1);

  CLI::App* keygen = cmd->add_subcommand("keygen", "Make a release key pair: KEY (secret, 0600) and KEY.pub");
  keygen->add_option("--out", a->out, "secret key file; the public key goes to <out>.pub")->required();
  keygen->callback([a, exit_code] { *exit_code = Keygen(*a); });

  CLI::App* sign = cmd->add_subcommand("sign", "Sign a raw payload binary IN into the image file OUT");
  sign->add_option("--key", a->key, "release secret key file (firmware keygen)")->required();
  sign->add_option("--version", a->version, "firmware version MAJOR.MINOR.PATCH")->required();
  sign->add_option("--hardware-revision", a->hardware_revision, "board hardware revision the image is for")
      ->default_val(1);
  sign->add_option("--security-version", a->security_version, "anti-rollback security version")->default_val(0);
  sign->add_option("IN", a->in, "payload (the application binary)")->required();
  sign->add_option("OUT", a->out, "signed image file")->required();
  sign->callback([a, exit_code] { *exit_code = Sign(*a); });

  CLI::App* upload = cmd->add_subcommand("upload", "Upload a signed image to the gateway (checked there)");
  AddApiFlags(upload, &a->api);
  upload->add_option("FILE", a->file, "signed image file")->required();
  upload->callback([a, exit_code] { *exit_code = Upload(*a); });

  CLI::App* list = cmd->add_subcommand("list", "List the gateway's firmware images");
  AddApiFlags(list, &a->api);
  list->callback([a, exit_code] {
    auto c = ConnectClient(a->api, exit_code);
    if (!c) return;
    auto ctx = c->NewContext();
    api::ListFirmwareResponse res;
    if ((*exit_code = ReportStatus("firmware list", c->firmware().ListFirmware(ctx.get(), {}, &res))) != 0) return;
    if (a->api.json) return PrintJson(res);
    std::vector<const api::FirmwareImage*> images;
    for (const auto& i : res.images()) images.push_back(&i);
    PrintImages(images);
  });

  CLI::App* del = cmd->add_subcommand("delete", "Delete an image (refused while a rollout uses it)");
  AddApiFlags(del, &a->api);
  del->add_option("ID", a->id, "image id (see firmware list)")->required();
  del->callback([a, exit_code] {
    auto c = ConnectClient(a->api, exit_code);
    if (!c) return;
    api::DeleteFirmwareRequest req;
    req.set_id(a->id);
    auto ctx = c->NewContext();
    google::protobuf::Empty res;
    *exit_code = ReportStatus("firmware delete " + std::to_string(a->id), c->firmware().DeleteFirmware(ctx.get(), req, &res));
  });
}

}  // namespace uwb
