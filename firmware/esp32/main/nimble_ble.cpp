#include "nimble_ble.h"

#include <cstring>

#include "esp_log.h"
#include "firmware_events.h"
#include "host/ble_hs.h"
#include "host/util/util.h"
#include "nimble/nimble_port.h"
#include "nimble/nimble_port_freertos.h"
#include "services/gap/ble_svc_gap.h"
#include "services/gatt/ble_svc_gatt.h"

namespace uwb::esp32 {
namespace {

constexpr const char* kTag = "uwb_ble";
NimbleBle* g_ble = nullptr;  // NimBLE's sync and host-task callbacks take no argument

// 6e5f000N-1b0c-4f7e-9a5d-7c2b8e3f0a10, little-endian as NimBLE stores 128-bit UUIDs.
#define UWB_BLE_UUID(n) \
  BLE_UUID128_INIT(0x10, 0x0a, 0x3f, 0x8e, 0x2b, 0x7c, 0x5d, 0x9a, 0x7e, 0x4f, 0x0c, 0x1b, n, 0x00, 0x5f, 0x6e)
const ble_uuid128_t kServiceUuid = UWB_BLE_UUID(0x01);
const ble_uuid128_t kAnchorTableUuid = UWB_BLE_UUID(0x02);
const ble_uuid128_t kGatewayUuid = UWB_BLE_UUID(0x03);
#undef UWB_BLE_UUID

uint16_t g_val_handles[2] = {0, 0};  // kBleAnchorTable, kBleGateway

// The characteristic id (ble_config_codec.h) travels in the access callback's `arg`.
void* IdArg(uint16_t id) { return reinterpret_cast<void*>(static_cast<uintptr_t>(id)); }

}  // namespace

int NimbleBle::Access(uint16_t /*conn*/, uint16_t /*attr*/, ble_gatt_access_ctxt* ctxt, void* arg) {
  NimbleBle* self = g_ble;
  if (self == nullptr || self->handler_ == nullptr) return BLE_ATT_ERR_UNLIKELY;
  xSemaphoreTake(self->done_, 0);  // drop a late answer to an access that timed out
  self->id_ = static_cast<uint16_t>(reinterpret_cast<uintptr_t>(arg));
  if (ctxt->op == BLE_GATT_ACCESS_OP_READ_CHR) {
    self->op_ = Op::kRead;
  } else if (ctxt->op == BLE_GATT_ACCESS_OP_WRITE_CHR) {
    self->op_ = Op::kWrite;
    uint16_t n = 0;
    if (ble_hs_mbuf_to_flat(ctxt->om, self->value_, sizeof self->value_, &n) != 0) {
      return BLE_ATT_ERR_INVALID_ATTR_VALUE_LEN;
    }
    self->len_ = n;
  } else {
    return BLE_ATT_ERR_UNLIKELY;
  }
  self->pending_.store(true);
  xTaskNotify(self->task_, kEventBle, eSetBits);
  if (xSemaphoreTake(self->done_, pdMS_TO_TICKS(kAccessTimeoutMs)) != pdTRUE) {
    self->pending_.store(false);
    return BLE_ATT_ERR_UNLIKELY;  // the firmware task did not answer in time
  }
  if (self->att_error_ != 0) return self->att_error_;
  if (self->op_ == Op::kRead) {
    return os_mbuf_append(ctxt->om, self->value_, static_cast<uint16_t>(self->len_)) == 0
               ? 0 : BLE_ATT_ERR_INSUFFICIENT_RES;
  }
  return 0;
}

void NimbleBle::Service() {
  if (connection_changed_.exchange(false) && handler_ != nullptr) handler_->OnConnectionChanged(connected_.load());
  if (!pending_.load()) return;
  att_error_ = 0;
  if (handler_ == nullptr) {
    att_error_ = BLE_ATT_ERR_UNLIKELY;
  } else if (op_ == Op::kRead) {
    const Result<size_t> n = handler_->OnRead(id_, value_, sizeof value_);
    if (n.ok()) {
      len_ = n.value();
    } else {
      att_error_ = BLE_ATT_ERR_UNLIKELY;
    }
  } else {
    const Status s = handler_->OnWrite(id_, value_, len_);
    if (!s.ok()) {
      att_error_ = s.code() == StatusCode::kFailedPrecondition ? BLE_ATT_ERR_WRITE_NOT_PERMITTED
                                                               : BLE_ATT_ERR_INVALID_ATTR_VALUE_LEN;
      ESP_LOGW(kTag, "write of characteristic %u refused: %s", id_, s.message());
    }
  }
  pending_.store(false);
  xSemaphoreGive(done_);
}

int NimbleBle::GapEvent(ble_gap_event* event, void* /*arg*/) {
  NimbleBle* self = g_ble;
  switch (event->type) {
    case BLE_GAP_EVENT_CONNECT:
      if (event->connect.status == 0) {
        self->conn_handle_.store(event->connect.conn_handle);
        self->connected_.store(true);
        self->connection_changed_.store(true);
        xTaskNotify(self->task_, kEventBle, eSetBits);
      } else {
        self->Advertise();
      }
      return 0;
    case BLE_GAP_EVENT_DISCONNECT:
      self->connected_.store(false);
      self->connection_changed_.store(true);
      xTaskNotify(self->task_, kEventBle, eSetBits);
      self->Advertise();
      return 0;
    case BLE_GAP_EVENT_ADV_COMPLETE:
      self->Advertise();
      return 0;
    default:
      return 0;
  }
}

void NimbleBle::Advertise() {
  if (!advertising_wanted_.load() || connected_.load()) return;
  ble_hs_adv_fields fields = {};
  fields.flags = BLE_HS_ADV_F_DISC_GEN | BLE_HS_ADV_F_BREDR_UNSUP;
  fields.name = reinterpret_cast<const uint8_t*>(name_);
  fields.name_len = static_cast<uint8_t>(std::strlen(name_));
  fields.name_is_complete = 1;
  if (ble_gap_adv_set_fields(&fields) != 0) {
    ESP_LOGE(kTag, "advertising data rejected (name too long?)");
    return;
  }
  ble_gap_adv_params params = {};
  params.conn_mode = BLE_GAP_CONN_MODE_UND;
  params.disc_mode = BLE_GAP_DISC_MODE_GEN;
  const int rc = ble_gap_adv_start(own_addr_type_, nullptr, BLE_HS_FOREVER, &params, &NimbleBle::GapEvent, this);
  if (rc != 0 && rc != BLE_HS_EALREADY) ESP_LOGE(kTag, "ble_gap_adv_start failed: %d", rc);
}

void NimbleBle::OnSync() {
  NimbleBle* self = g_ble;
  ble_hs_util_ensure_addr(0);
  if (ble_hs_id_infer_auto(0, &self->own_addr_type_) != 0) {
    ESP_LOGE(kTag, "no usable BLE address");
    return;
  }
  self->Advertise();
}

void NimbleBle::HostTask(void* /*param*/) {
  nimble_port_run();  // returns after nimble_port_stop(), which this firmware never calls
  nimble_port_freertos_deinit();
}

Status NimbleBle::Start(hal::BleGattHandler* handler) {
  handler_ = handler;
  if (!stack_up_) {
    g_ble = this;
    done_ = xSemaphoreCreateBinaryStatic(&done_buf_);
    if (nimble_port_init() != ESP_OK) return Status(StatusCode::kUnavailable, "ble: nimble_port_init failed");
    ble_svc_gap_init();
    ble_svc_gatt_init();
    static const ble_gatt_chr_def kChars[] = {
        {.uuid = &kAnchorTableUuid.u, .access_cb = &NimbleBle::Access, .arg = IdArg(1),
         .descriptors = nullptr, .flags = BLE_GATT_CHR_F_READ | BLE_GATT_CHR_F_WRITE | BLE_GATT_CHR_F_NOTIFY,
         .min_key_size = 0, .val_handle = &g_val_handles[0], .cpfd = nullptr},
        {.uuid = &kGatewayUuid.u, .access_cb = &NimbleBle::Access, .arg = IdArg(2),
         .descriptors = nullptr, .flags = BLE_GATT_CHR_F_READ | BLE_GATT_CHR_F_WRITE | BLE_GATT_CHR_F_NOTIFY,
         .min_key_size = 0, .val_handle = &g_val_handles[1], .cpfd = nullptr},
        {},  // end
    };
    static const ble_gatt_svc_def kServices[] = {
        {.type = BLE_GATT_SVC_TYPE_PRIMARY, .uuid = &kServiceUuid.u, .includes = nullptr, .characteristics = kChars},
        {},  // end
    };
    if (ble_gatts_count_cfg(kServices) != 0 || ble_gatts_add_svcs(kServices) != 0) {
      return Status(StatusCode::kInternal, "ble: GATT table rejected");
    }
    if (ble_svc_gap_device_name_set(name_) != 0) return Status(StatusCode::kInvalidArgument, "ble: device name rejected");
    ble_hs_cfg.sync_cb = &NimbleBle::OnSync;
    advertising_wanted_.store(true);
    nimble_port_freertos_init(&NimbleBle::HostTask);
    stack_up_ = true;
    return Status::Ok();
  }
  advertising_wanted_.store(true);
  if (ble_hs_synced()) Advertise();
  return Status::Ok();
}

void NimbleBle::Stop() {
  advertising_wanted_.store(false);
  if (!stack_up_) return;
  ble_gap_adv_stop();
  if (connected_.load()) ble_gap_terminate(conn_handle_.load(), BLE_ERR_REM_USER_CONN_TERM);
  handler_ = nullptr;
}

Status NimbleBle::Notify(uint16_t id, const uint8_t* data, size_t len) {
  if (len > hal::kMaxGattValueBytes) return Status(StatusCode::kInvalidArgument, "ble: value longer than kMaxGattValueBytes");
  if (id < 1 || id > 2) return Status(StatusCode::kInvalidArgument, "ble: no such characteristic");
  if (!connected_.load()) return Status(StatusCode::kFailedPrecondition, "ble: not connected");
  os_mbuf* om = ble_hs_mbuf_from_flat(data, static_cast<uint16_t>(len));
  if (om == nullptr) return Status(StatusCode::kResourceExhausted, "ble: no mbuf for the notification");
  if (ble_gatts_notify_custom(conn_handle_.load(), g_val_handles[id - 1], om) != 0) {
    return Status(StatusCode::kUnavailable, "ble: notification not sent");
  }
  return Status::Ok();
}

}  // namespace uwb::esp32
