// POST /v1/firmware: the firmware upload over HTTP (issue 14; docs/api.md "Firmware"). The body is
// the image file as application/octet-stream, streamed to a temporary file in the repository's
// incoming/ directory (never buffered whole) with a hard limit of kMaxImageFileBytes (160-byte
// header + 16 MiB): beyond it 413 and nothing is kept. Authorisation as for the other mutating
// routes: "Authorization: Bearer <token>" with the operator role (401 / 403 with the reason).
// 415 for another Content-Type. Once the body is complete the repository verifies it on the store
// thread: 201 with the image's JSON (the FirmwareImage message, as GET /v1/firmware/{id}), or 400
// naming the reason it was refused (409 for a file already stored).
// Thread-safety: the route runs on the HTTP server's strands; the checks on the store thread.
#pragma once

#include "daemon/api/api_services.h"
#include "daemon/http/http_router.h"

namespace uwb {

// `deps` (store, tokens, firmware) must outlive the router's use.
void AddFirmwareUploadRoute(const ApiDeps& deps, HttpRouter* router);

}  // namespace uwb
