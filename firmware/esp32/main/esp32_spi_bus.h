// Esp32SpiBus: the DW3000's SpiBus over ESP-IDF spi_master (VSPI = SPI3_HOST by default).
//
// Two spi_master devices on the same bus, one per clock rate (slow before the DW3000's PLL locks,
// fast after; the driver switches with SetSlowClock()), both without a hardware chip select: CS is
// a GPIO held low for the whole Transfer() (header and data are one polled transaction).
// Threading: one context (the firmware task). Memory: fixed DMA-capable buffers, no allocation
// after Init().
#pragma once

#include <cstddef>
#include <cstdint>

#include "driver/spi_master.h"
#include "firmware/drivers/dw3000/spi_bus.h"

namespace uwb::esp32 {

struct SpiPins {
  spi_host_device_t host = SPI3_HOST;
  int sclk = 18, miso = 19, mosi = 23, cs = 4;
  int slow_hz = 4'000'000;   // DW3000: at most 7 MHz before PLL lock
  int fast_hz = 20'000'000;  // DW3000: at most 38 MHz after
};

class Esp32SpiBus final : public drivers::dw3000::SpiBus {
 public:
  // Largest header + data of one transfer (the driver moves at most a 127-byte frame at once).
  static constexpr size_t kMaxTransferBytes = 2 + 256;

  // Initialises the bus and both devices; ESP_OK or the spi_master / gpio error.
  esp_err_t Init(const SpiPins& pins);

  Status Transfer(const uint8_t* header, size_t header_len, const uint8_t* tx, uint8_t* rx,
                  size_t len) override;
  void SetSlowClock(bool slow) override { slow_ = slow; }

 private:
  spi_device_handle_t slow_dev_ = nullptr;
  spi_device_handle_t fast_dev_ = nullptr;
  int cs_ = -1;
  bool slow_ = true;
};

}  // namespace uwb::esp32
