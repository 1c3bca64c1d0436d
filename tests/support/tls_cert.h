// Test support: a self-signed TLS certificate made at run time with the openssl CLI (no key or
// certificate is checked in). Test-only; blocks while openssl runs.
#pragma once

#include <cstdlib>
#include <string>

namespace uwb::testing {

// Writes <dir>/cert.pem and <dir>/key.pem: P-256, valid 2 days, CN and subjectAltName "localhost"
// and IP 127.0.0.1; the certificate is its own root (the client's CA file). openssl's output goes
// to <dir>/openssl.log. False if openssl failed.
inline bool MakeSelfSignedCert(const std::string& dir, std::string* cert, std::string* key) {
  *cert = dir + "/cert.pem";
  *key = dir + "/key.pem";
  const std::string cmd = "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2 "
                          "-subj /CN=localhost -addext subjectAltName=DNS:localhost,IP:127.0.0.1 -keyout " +
                          *key + " -out " + *cert + " >" + dir + "/openssl.log 2>&1";
  return std::system(cmd.c_str()) == 0;
}

}  // namespace uwb::testing
