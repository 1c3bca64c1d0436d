# ESP-IDF component manager dependencies of the portable firmware (idf.py fetches them into
# managed_components/ at the first build).
dependencies:
  idf: ">=5.0"
  # core/ (estimation, geometry): header-only Eigen, the 3.4 series the host build uses (Debian 12:
  # 3.4.0); the registry's 5.x is untested with this code.
  espressif/eigen: "~3.4.0"
  # core/protocol's crypto seam (X25519 crypto_kx, XChaCha20-Poly1305, BLAKE2b): libsodium on the
  # host, this port of it on the ESP32. Not in ESP-IDF itself since v5.0.
  espressif/libsodium: "^1.0.20"
