#include "esp32_spi_bus.h"

#include <cstring>

#include "driver/gpio.h"
#include "esp_attr.h"

namespace uwb::esp32 {
namespace {

// DMA-capable (internal RAM, word-aligned) transfer buffers; one bus, one context.
WORD_ALIGNED_ATTR DMA_ATTR uint8_t g_tx[Esp32SpiBus::kMaxTransferBytes];
WORD_ALIGNED_ATTR DMA_ATTR uint8_t g_rx[Esp32SpiBus::kMaxTransferBytes];

esp_err_t AddDevice(spi_host_device_t host, int hz, spi_device_handle_t* out) {
  spi_device_interface_config_t dev = {};
  dev.mode = 0;  // CPOL 0, CPHA 0, MSB first
  dev.clock_speed_hz = hz;
  dev.spics_io_num = -1;  // CS is a GPIO (see the header)
  dev.queue_size = 1;
  return spi_bus_add_device(host, &dev, out);
}

}  // namespace

esp_err_t Esp32SpiBus::Init(const SpiPins& pins) {
  cs_ = pins.cs;
  gpio_config_t cs = {};
  cs.pin_bit_mask = 1ULL << pins.cs;
  cs.mode = GPIO_MODE_OUTPUT;
  esp_err_t err = gpio_config(&cs);
  if (err != ESP_OK) return err;
  gpio_set_level(static_cast<gpio_num_t>(cs_), 1);

  spi_bus_config_t bus = {};
  bus.sclk_io_num = pins.sclk;
  bus.miso_io_num = pins.miso;
  bus.mosi_io_num = pins.mosi;
  bus.quadwp_io_num = -1;
  bus.quadhd_io_num = -1;
  bus.max_transfer_sz = static_cast<int>(kMaxTransferBytes);
  err = spi_bus_initialize(pins.host, &bus, SPI_DMA_CH_AUTO);
  if (err != ESP_OK) return err;
  err = AddDevice(pins.host, pins.slow_hz, &slow_dev_);
  if (err != ESP_OK) return err;
  return AddDevice(pins.host, pins.fast_hz, &fast_dev_);
}

Status Esp32SpiBus::Transfer(const uint8_t* header, size_t header_len, const uint8_t* tx,
                             uint8_t* rx, size_t len) {
  const size_t total = header_len + len;
  if (header_len == 0 || header_len > 2 || total > kMaxTransferBytes) {
    return Status(StatusCode::kInvalidArgument, "esp32 spi: transfer longer than the bus buffer");
  }
  if (slow_dev_ == nullptr) return Status(StatusCode::kFailedPrecondition, "esp32 spi: bus not initialised");
  std::memcpy(g_tx, header, header_len);
  if (tx != nullptr) {
    std::memcpy(g_tx + header_len, tx, len);
  } else {
    std::memset(g_tx + header_len, 0, len);
  }
  spi_transaction_t t = {};
  t.length = total * 8;
  t.rxlength = total * 8;
  t.tx_buffer = g_tx;
  t.rx_buffer = g_rx;
  gpio_set_level(static_cast<gpio_num_t>(cs_), 0);
  const esp_err_t err = spi_device_polling_transmit(slow_ ? slow_dev_ : fast_dev_, &t);
  gpio_set_level(static_cast<gpio_num_t>(cs_), 1);
  if (err != ESP_OK) return Status(StatusCode::kUnavailable, "esp32 spi: spi_device_polling_transmit failed");
  if (rx != nullptr) std::memcpy(rx, g_rx + header_len, len);
  return Status::Ok();
}

}  // namespace uwb::esp32
