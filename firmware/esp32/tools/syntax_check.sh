#!/usr/bin/env bash
# Syntax-checks every BSP source of firmware/esp32/main with a host compiler (-fsyntax-only) against
# the real headers of an ESP-IDF checkout (ESP32 target). A development check, not part of CI:
# there is no Xtensa toolchain here, so this proves only that the BSP matches ESP-IDF's API
# (names, signatures, types), not that it links or runs. See docs/hardware.md.
#
# usage: firmware/esp32/tools/syntax_check.sh <esp-idf dir> [--with-portable | <source.cpp> ...]
#   <esp-idf dir>    an ESP-IDF v5.x tree WITH the submodules lwip/lwip and bt/host/nimble/nimble
#   --with-portable  also every C++ source components/uwb_portable compiles (its own CMakeLists.txt
#                    lists them); needs UWB_SODIUM_DIR
#   <source.cpp>     what to check instead (default: every firmware/esp32/main/*.cpp)
# Environment: NEWLIB_INCLUDE (below), UWB_NPB_GEN = where uwb/v1/device.npb.h is (default:
# build/ci/proto/gen of this checkout), CXX (default arm-none-eabi-g++), UWB_SODIUM_DIR = the
# espressif/libsodium component (its port_include/ and libsodium/ submodule) for core/protocol and
# other sources that include <sodium.h>.
# The minimal sdkconfig.h it needs is written to a temporary directory (never into the repo).
set -euo pipefail
idf=${1:?usage: syntax_check.sh <esp-idf dir> [<source.cpp> ...]}
shift
root=$(cd "$(dirname "$0")/../../.." && pwd)
gen=${UWB_NPB_GEN:-$root/build/ci/proto/gen}
sources=("$root"/firmware/esp32/main/*.cpp)
if [[ ${1:-} == --with-portable ]]; then
  # The component's source list, from its CMakeLists.txt run in script mode, idf_component_register defined to print the list.
  probe=$(mktemp /tmp/uwb-esp32-probe.XXXXXX.cmake)
  printf '%s\n' 'macro(idf_component_register)' \
    'cmake_parse_arguments(_ "" "" "SRCS;INCLUDE_DIRS;REQUIRES" ${ARGN})' \
    'foreach(s ${__SRCS})' 'message("${s}")' 'endforeach()' 'return()' 'endmacro()' \
    "include($root/firmware/esp32/components/uwb_portable/CMakeLists.txt)" > "$probe"
  mapfile -t portable < <(cmake -P "$probe" 2>&1)
  rm -f "$probe"
  sources+=("${portable[@]}")
elif [[ $# -gt 0 ]]; then
  sources=("$@")
fi
[[ -f $gen/uwb/v1/device.npb.h ]] || { echo "no $gen/uwb/v1/device.npb.h: build the host preset first (cmake --build --preset ci --target uwb_proto_nanopb)" >&2; exit 2; }
for sub in lwip/lwip/src/include/lwip/sockets.h bt/host/nimble/nimble/nimble/host/include/host/ble_hs.h; do
  [[ -f $idf/components/$sub ]] || { echo "missing $idf/components/$sub (submodule not checked out?)" >&2; exit 2; }
done
tmp=$(mktemp -d /tmp/uwb-esp32-check.XXXXXX)
trap 'rm -rf "$tmp"' EXIT

# sdkconfig.h: the options of firmware/esp32/sdkconfig.defaults and Kconfig.projbuild that headers
# test, plus the ESP32 defaults idf.py would generate for them.
cat > "$tmp/sdkconfig.h" <<'CFG'
#pragma once
#define CONFIG_IDF_TARGET "esp32"
#define CONFIG_IDF_TARGET_ESP32 1
#define CONFIG_LIBC_NEWLIB 1
#define CONFIG_LIBC_STDOUT_LINE_ENDING_CRLF 1
#define CONFIG_LIBC_STDIN_LINE_ENDING_CR 1
#define CONFIG_IDF_TARGET_ARCH_XTENSA 1
#define CONFIG_IDF_TARGET_ARCH "xtensa"
#define CONFIG_IDF_FIRMWARE_CHIP_ID 0x0000
#define CONFIG_SOC_CPU_CORES_NUM 2
#define CONFIG_FREERTOS_HZ 1000
#define CONFIG_FREERTOS_NUMBER_OF_CORES 2
#define CONFIG_FREERTOS_MAX_TASK_NAME_LEN 16
#define CONFIG_FREERTOS_TASK_NOTIFICATION_ARRAY_ENTRIES 1
#define CONFIG_FREERTOS_IDLE_TASK_STACKSIZE 1536
#define CONFIG_FREERTOS_ISR_STACKSIZE 1536
#define CONFIG_FREERTOS_TIMER_TASK_STACK_DEPTH 2048
#define CONFIG_FREERTOS_TIMER_QUEUE_LENGTH 10
#define CONFIG_FREERTOS_TIMER_TASK_PRIORITY 1
#define CONFIG_FREERTOS_TIMER_SERVICE_TASK_CORE_AFFINITY 0x7FFFFFFF
#define CONFIG_FREERTOS_QUEUE_REGISTRY_SIZE 0
#define CONFIG_FREERTOS_CHECK_STACKOVERFLOW_CANARY 1
#define CONFIG_FREERTOS_SUPPORT_STATIC_ALLOCATION 1
#define CONFIG_FREERTOS_TICK_SUPPORT_CORETIMER 1
#define CONFIG_FREERTOS_CORETIMER_0 1
#define CONFIG_FREERTOS_SYSTICK_USES_CCOUNT 1
#define CONFIG_FREERTOS_PORT 1
#define CONFIG_FREERTOS_ISR_STACKSIZE 1536
#define CONFIG_FREERTOS_INTERRUPT_BACKTRACE 1
#define CONFIG_FREERTOS_DEBUG_OCDAWARE 1
#define CONFIG_FREERTOS_ENABLE_TASK_SNAPSHOT 1
#define CONFIG_LOG_DEFAULT_LEVEL 3
#define CONFIG_LOG_MAXIMUM_LEVEL 3
#define CONFIG_LOG_TIMESTAMP_SOURCE_RTOS 1
#define CONFIG_LOG_VERSION_1 1
#define CONFIG_LOG_VERSION 1
#define CONFIG_ESP_TIMER_TASK_STACK_SIZE 3584
#define CONFIG_ESP_TIMER_SUPPORTS_ISR_DISPATCH_METHOD 1
#define CONFIG_ESP_SYSTEM_CHECK_INT_LEVEL_5 1
#define CONFIG_ESP_DEFAULT_CPU_FREQ_MHZ 240
#define CONFIG_XTAL_FREQ 40
#define CONFIG_ESP32_REV_MIN_FULL 0
#define CONFIG_ESP_REV_MIN_FULL 0
#define CONFIG_ESP_MAIN_TASK_STACK_SIZE 3584
#define CONFIG_ESP_CONSOLE_UART_DEFAULT 1
#define CONFIG_ESP_CONSOLE_UART 1
#define CONFIG_ESP_CONSOLE_UART_NUM 0
#define CONFIG_ESP_CONSOLE_UART_BAUDRATE 115200
#define CONFIG_ESP_WIFI_STATIC_RX_BUFFER_NUM 10
#define CONFIG_ESP_WIFI_DYNAMIC_RX_BUFFER_NUM 32
#define CONFIG_ESP_WIFI_DYNAMIC_TX_BUFFER 1
#define CONFIG_ESP_WIFI_TX_BUFFER_TYPE 1
#define CONFIG_ESP_WIFI_DYNAMIC_TX_BUFFER_NUM 32
#define CONFIG_ESP_WIFI_STATIC_RX_MGMT_BUFFER 1
#define CONFIG_ESP_WIFI_DYNAMIC_RX_MGMT_BUF 0
#define CONFIG_ESP_WIFI_TX_HETB_QUEUE_NUM 3
#define CONFIG_ESP_WIFI_STA_DISCONNECTED_PM_ENABLE 1
#define CONFIG_ESP_WIFI_RX_MGMT_BUF_NUM_DEF 5
#define CONFIG_ESP_WIFI_AMPDU_TX_ENABLED 1
#define CONFIG_ESP_WIFI_TX_BA_WIN 6
#define CONFIG_ESP_WIFI_AMPDU_RX_ENABLED 1
#define CONFIG_ESP_WIFI_RX_BA_WIN 6
#define CONFIG_ESP_WIFI_NVS_ENABLED 1
#define CONFIG_ESP_WIFI_TASK_PINNED_TO_CORE_0 1
#define CONFIG_ESP_WIFI_SOFTAP_BEACON_MAX_LEN 752
#define CONFIG_ESP_WIFI_MGMT_SBUF_NUM 32
#define CONFIG_ESP_WIFI_ENABLE_WPA3_SAE 1
#define CONFIG_ESP_WIFI_ESPNOW_MAX_ENCRYPT_NUM 7
#define CONFIG_ESP_COEX_SW_COEXIST_ENABLE 1
#define CONFIG_ESP_NETIF_TCPIP_LWIP 1
#define CONFIG_LWIP_MAX_SOCKETS 10
#define CONFIG_LWIP_IPV4 1
#define CONFIG_LWIP_IPV6 1
#define CONFIG_LWIP_TCPIP_TASK_AFFINITY 0x7FFFFFFF
#define CONFIG_LWIP_TCPIP_RECVMBOX_SIZE 32
#define CONFIG_LWIP_UDP_RECVMBOX_SIZE 6
#define CONFIG_LWIP_TCP_SND_BUF_DEFAULT 5760
#define CONFIG_LWIP_TCP_WND_DEFAULT 5760
#define CONFIG_LWIP_TCP_MSS 1440
#define CONFIG_LWIP_DHCP_MAX_NTP_SERVERS 1
#define CONFIG_LWIP_SNTP_MAX_SERVERS 1
#define CONFIG_LWIP_ESP_LWIP_ASSERT 1
#define CONFIG_LWIP_TCPIP_TASK_STACK_SIZE 3072
#define CONFIG_LWIP_MAX_UDP_PCBS 16
#define CONFIG_LWIP_MAX_ACTIVE_TCP 16
#define CONFIG_LWIP_MAX_LISTENING_TCP 16
#define CONFIG_LWIP_TCP_MAXRTX 12
#define CONFIG_LWIP_TCP_SYNMAXRTX 12
#define CONFIG_LWIP_TCP_MSL 60000
#define CONFIG_LWIP_TCP_FIN_WAIT_TIMEOUT 20000
#define CONFIG_LWIP_TCP_RECVMBOX_SIZE 6
#define CONFIG_LWIP_TCP_ACCEPTMBOX_SIZE 6
#define CONFIG_LWIP_TCP_OVERSIZE_MSS 1
#define CONFIG_LWIP_TCP_RTO_TIME 1500
#define CONFIG_LWIP_LOOPBACK_MAX_PBUFS 8
#define CONFIG_LWIP_MAX_RAW_PCBS 16
#define CONFIG_LWIP_DNS_MAX_SERVERS 3
#define CONFIG_LWIP_DHCPS 1
#define CONFIG_LWIP_DHCPS_LEASE_UNIT 60
#define CONFIG_LWIP_DHCPS_MAX_STATION_NUM 8
#define CONFIG_LWIP_IP_DEFAULT_TTL 64
#define CONFIG_LWIP_IP4_REASSEMBLY 0
#define CONFIG_LWIP_IPV6_NUM_ADDRESSES 3
#define CONFIG_LWIP_ND6 1
#define CONFIG_LWIP_SO_REUSE 1
#define CONFIG_LWIP_SO_REUSE_RXTOALL 1
#define CONFIG_LWIP_TIMERS_ONDEMAND 1
#define CONFIG_LWIP_HOOK_IP6_ROUTE_NONE 1
#define CONFIG_LWIP_HOOK_ND6_GET_GW_NONE 1
#define CONFIG_LWIP_HOOK_NETCONN_EXT_RESOLVE_NONE 1
#define CONFIG_LWIP_HOOK_IP6_INPUT_DEFAULT 1
#define CONFIG_LWIP_HOOK_IP6_SELECT_SRC_ADDR_NONE 1
#define CONFIG_LWIP_HOOK_TCP_ISN_DEFAULT 1
#define CONFIG_LWIP_DHCP_OPTIONS_LEN 68
#define CONFIG_LWIP_NUM_NETIF_CLIENT_DATA 0
#define CONFIG_LWIP_DHCP_COARSE_TIMER_SECS 1
#define CONFIG_LWIP_ESP_MLDV6_REPORT 1
#define CONFIG_LWIP_MLDV6_TMR_INTERVAL 40
#define CONFIG_LWIP_IPV6_RDNSS_MAX_DNS_SERVERS 0
#define CONFIG_LWIP_IPV6_DHCP6 0
#define CONFIG_LWIP_IPV6_MEMP_NUM_ND6_QUEUE 3
#define CONFIG_LWIP_IPV6_ND6_NUM_NEIGHBORS 5
#define CONFIG_LWIP_IPV6_ND6_NUM_PREFIXES 5
#define CONFIG_LWIP_IPV6_ND6_NUM_ROUTERS 3
#define CONFIG_LWIP_IPV6_ND6_NUM_DESTINATIONS 10
#define CONFIG_LWIP_ARP_MAXAGE 300
#define CONFIG_LWIP_TCPIP_CORE_LOCKING 0
#define CONFIG_LWIP_CHECK_THREAD_SAFETY 0
#define CONFIG_LWIP_ESP_GRATUITOUS_ARP 1
#define CONFIG_LWIP_GARP_TMR_INTERVAL 60
#define CONFIG_LWIP_LOCAL_HOSTNAME "espressif"
#define CONFIG_LWIP_TCP_TMR_INTERVAL 250
#define CONFIG_LWIP_TCP_HIGH_SPEED_RETRANSMISSION 1
#define CONFIG_LWIP_ICMP 1
#define CONFIG_LWIP_BROADCAST_PING 0
#define CONFIG_LWIP_MULTICAST_PING 0
#define CONFIG_LWIP_DHCP_DOES_ARP_CHECK 1
#define CONFIG_LWIP_DHCP_RESTORE_LAST_IP 0
#define CONFIG_LWIP_NETIF_LOOPBACK 1
#define CONFIG_LWIP_IPV6_AUTOCONFIG 0
#define CONFIG_LWIP_MAX_SOCKETS 10
#define CONFIG_LWIP_SOCKET_OFFSET 0
#define CONFIG_VFS_SUPPORT_IO 1
#define CONFIG_VFS_SUPPORT_SELECT 1
#define CONFIG_NVS_ENCRYPTION 0
#define CONFIG_PARTITION_TABLE_CUSTOM 1
#define CONFIG_BOOTLOADER_APP_ROLLBACK_ENABLE 1
#define CONFIG_APP_ROLLBACK_ENABLE 1
#define CONFIG_SPI_FLASH_ROM_DRIVER_PATCH 1
#define CONFIG_ESPTOOLPY_FLASHSIZE_4MB 1
#define CONFIG_BT_ENABLED 1
#define CONFIG_BT_CONTROLLER_ENABLED 1
#define CONFIG_BT_NIMBLE_ENABLED 1
#define CONFIG_BT_NIMBLE_ROLE_PERIPHERAL 1
#define CONFIG_BT_NIMBLE_MAX_CONNECTIONS 1
#define CONFIG_BT_NIMBLE_MAX_BONDS 3
#define CONFIG_BT_NIMBLE_MAX_CCCDS 8
#define CONFIG_BT_NIMBLE_L2CAP_COC_MAX_NUM 0
#define CONFIG_BT_NIMBLE_PINNED_TO_CORE 0
#define CONFIG_BT_NIMBLE_HOST_TASK_STACK_SIZE 4096
#define CONFIG_BT_NIMBLE_ATT_PREFERRED_MTU 247
#define CONFIG_BT_NIMBLE_SVC_GAP_DEVICE_NAME "uwb-board"
#define CONFIG_BT_NIMBLE_GAP_DEVICE_NAME_MAX_LEN 31
#define CONFIG_BT_NIMBLE_SVC_GAP_APPEARANCE 0x0
#define CONFIG_BT_NIMBLE_MSYS_1_BLOCK_COUNT 12
#define CONFIG_BT_NIMBLE_MSYS_1_BLOCK_SIZE 256
#define CONFIG_BT_NIMBLE_MSYS_2_BLOCK_COUNT 24
#define CONFIG_BT_NIMBLE_MSYS_2_BLOCK_SIZE 320
#define CONFIG_BT_NIMBLE_TRANSPORT_ACL_FROM_LL_COUNT 24
#define CONFIG_BT_NIMBLE_TRANSPORT_ACL_SIZE 255
#define CONFIG_BT_NIMBLE_TRANSPORT_EVT_SIZE 70
#define CONFIG_BT_NIMBLE_TRANSPORT_EVT_COUNT 30
#define CONFIG_BT_NIMBLE_TRANSPORT_EVT_DISCARD_COUNT 8
#define CONFIG_BT_NIMBLE_GATT_MAX_PROCS 4
#define CONFIG_BT_NIMBLE_RPA_TIMEOUT 900
#define CONFIG_BT_NIMBLE_CRYPTO_STACK_MBEDTLS 1
#define CONFIG_BT_NIMBLE_HS_FLOW_CTRL 0
#define CONFIG_BT_NIMBLE_SM_LEGACY 1
#define CONFIG_BT_NIMBLE_SM_SC 1
#define CONFIG_BT_NIMBLE_WHITELIST_SIZE 12
#define CONFIG_BT_NIMBLE_EXT_ADV 0
#define CONFIG_BT_NIMBLE_MEM_ALLOC_MODE_INTERNAL 1
#define CONFIG_BT_NIMBLE_LOG_LEVEL 1
#define CONFIG_BT_NIMBLE_LOG_LEVEL_INFO 1
#define CONFIG_BT_NIMBLE_HCI_EVT_HI_BUF_COUNT 30
#define CONFIG_BT_NIMBLE_HCI_EVT_LO_BUF_COUNT 8
#define CONFIG_BT_NIMBLE_ACL_BUF_COUNT 24
#define CONFIG_BT_NIMBLE_ACL_BUF_SIZE 255
#define CONFIG_BT_NIMBLE_HCI_EVT_BUF_SIZE 70
#define CONFIG_BT_CTRL_BLE_MAX_ACT 6
#define CONFIG_BTDM_CTRL_MODE_BLE_ONLY 1
#define CONFIG_BTDM_CTRL_BLE_MAX_CONN 3
#define CONFIG_BTDM_CTRL_BLE_MAX_CONN_EFF 3
#define CONFIG_BTDM_CTRL_BR_EDR_MAX_ACL_CONN_EFF 0
#define CONFIG_BTDM_CTRL_BR_EDR_MAX_SYNC_CONN_EFF 0
#define CONFIG_BTDM_CTRL_PINNED_TO_CORE 0
#define CONFIG_BTDM_CTRL_HCI_MODE_VHCI 1
#define CONFIG_BTDM_CTRL_HLI 1
#define CONFIG_BTDM_SCAN_DUPL_CACHE_SIZE 100
#define CONFIG_BTDM_CTRL_FULL_SCAN_SUPPORTED 1
#define CONFIG_BTDM_BLE_SCAN_DUPL 1
#define CONFIG_BTDM_SCAN_DUPL_TYPE 0
#define CONFIG_BTDM_MESH_DUPL_SCAN_CACHE_SIZE 100
#define CONFIG_BTDM_BLE_SLEEP_CLOCK_ACCURACY_INDEX_EFF 1
#define CONFIG_BTDM_CTRL_BLE_MAX_CONN_EFF 3
#define CONFIG_BTDM_CTRL_PCM_ROLE_EFF 0
#define CONFIG_BTDM_CTRL_PCM_POLAR_EFF 0
#define CONFIG_BTDM_CTRL_PINNED_TO_CORE 0
#define CONFIG_BTDM_CTRL_LPCLK_SEL_MAIN_XTAL 1
#define CONFIG_BTDM_CTRL_BLE_MAX_CONN 3
#define CONFIG_BT_CTRL_BLE_SCAN_DUPL 1
#define CONFIG_BT_ALARM_MAX_NUM 50
#define CONFIG_UWB_PIN_RST 27
#define CONFIG_UWB_PIN_IRQ 34
#define CONFIG_UWB_PIN_CS 4
#define CONFIG_UWB_PIN_SCLK 18
#define CONFIG_UWB_PIN_MISO 19
#define CONFIG_UWB_PIN_MOSI 23
#define CONFIG_UWB_PIN_WAKEUP -1
#define CONFIG_UWB_SPI_SLOW_HZ 4000000
#define CONFIG_UWB_SPI_FAST_HZ 20000000
#define CONFIG_UWB_LED0_GPIO 2
#define CONFIG_UWB_LED1_GPIO -1
#define CONFIG_UWB_BUTTON0_GPIO 0
#define CONFIG_UWB_BLE_CONFIG_SERVICE 1
#define CONFIG_UWB_FIRMWARE_TASK_STACK 16384
#define CONFIG_UWB_FIRMWARE_TASK_PRIORITY 10
#define CONFIG_UWB_FIRMWARE_TASK_CORE 1
CFG

c=$idf/components
incs=(
  "$tmp" "$root" "$gen"
  "$c/newlib/platform_include"
  "$c/freertos/config/include" "$c/freertos/config/include/freertos" "$c/freertos/config/xtensa/include"
  "$c/freertos/FreeRTOS-Kernel/include" "$c/freertos/FreeRTOS-Kernel/portable/xtensa/include"
  "$c/freertos/FreeRTOS-Kernel/portable/xtensa/include/freertos"
  "$c/freertos/esp_additions/include"
  "$c/xtensa/include" "$c/xtensa/esp32/include" "$c/xtensa/deprecated_include"
  "$c/esp_common/include" "$c/esp_system/include" "$c/esp_system/port/soc"
  "$c/esp_hw_support/include" "$c/esp_hw_support/include/soc" "$c/esp_hw_support/include/soc/esp32"
  "$c/esp_hw_support/port/esp32/." "$c/esp_hw_support/port/esp32/include"
  "$c/esp_hw_support/dma/include" "$c/esp_hw_support/ldo/include" "$c/esp_hw_support/debug_probe/include"
  "$c/esp_hw_support/mspi_timing_tuning/include" "$c/esp_hw_support/power_supply/include"
  "$c/esp_rom/include" "$c/esp_rom/esp32/include" "$c/esp_rom/esp32/include/esp32" "$c/esp_rom/esp32"
  "$c/soc/include" "$c/soc/esp32" "$c/soc/esp32/include" "$c/soc/esp32/register"
  "$c/hal/platform_port/include" "$c/hal/esp32/include" "$c/hal/include"
  "$c/log/include" "$c/heap/include" "$c/esp_pm/include" "$c/esp_ringbuf/include"
  "$c/esp_driver_spi/include" "$c/esp_driver_gpio/include" "$c/esp_driver_uart/include"
  "$c/esp_timer/include" "$c/nvs_flash/include" "$c/esp_partition/include"
  "$c/app_update/include" "$c/bootloader_support/include" "$c/esp_app_format/include"
  "$c/esp_bootloader_format/include" "$c/spi_flash/include"
  "$c/esp_wifi/include" "$c/esp_wifi/include/local" "$c/esp_wifi/wifi_apps/include"
  "$c/esp_wifi/wifi_apps/nan_app/include" "$c/esp_event/include" "$c/esp_netif/include"
  "$c/esp_phy/include" "$c/esp_phy/esp32/include" "$c/esp_coex/include"
  "$c/lwip/include" "$c/lwip/include/apps" "$c/lwip/include/apps/sntp" "$c/lwip/lwip/src/include"
  "$c/lwip/port/include" "$c/lwip/port/freertos/include" "$c/lwip/port/esp32xx/include"
  "$c/lwip/port/esp32xx/include/arch" "$c/lwip/port/esp32xx/include/sys"
  "$c/vfs/include" "$c/esp_vfs_console/include"
  "$c/bt/include/esp32/include" "$c/bt/common/osi/include" "$c/bt/common/api/include/api"
  "$c/bt/common/btc/profile/esp/blufi/include" "$c/bt/common/btc/profile/esp/include"
  "$c/bt/common/hci_log/include" "$c/bt/common/ble_log/include" "$c/bt/common/include"
  "$c/bt/porting/include" "$c/bt/porting/mem" "$c/bt/porting/npl/freertos/include"
  "$c/bt/host/nimble/nimble/nimble/include" "$c/bt/host/nimble/nimble/nimble/host/include"
  "$c/bt/host/nimble/nimble/porting/nimble/include" "$c/bt/host/nimble/nimble/porting/npl/freertos/include"
  "$c/bt/host/nimble/nimble/nimble/host/services/gap/include"
  "$c/bt/host/nimble/nimble/nimble/host/services/gatt/include"
  "$c/bt/host/nimble/nimble/nimble/host/util/include" "$c/bt/host/nimble/nimble/nimble/host/store/config/include"
  "$c/bt/host/nimble/nimble/nimble/transport/include" "$c/bt/host/nimble/nimble/nimble/transport/common/hci_h4/include"
  "$c/bt/host/nimble/esp-hci/include" "$c/bt/host/nimble/port/include"
  "$c/bt/host/nimble/nimble/porting/nimble/include/os"
)
# The compiler: arm-none-eabi-g++ (installed for the MCU proof) with newlib's headers: a 32-bit
# newlib target like the ESP32's xtensa-esp32-elf (int32_t is long, size_t is unsigned int), which
# the x86-64 glibc g++ is not. newlib headers: Debian libnewlib-dev (/usr/include/newlib), or
# unpacked with `apt-get download libnewlib-dev && dpkg -x libnewlib-dev_*.deb <dir>` and passed as
# NEWLIB_INCLUDE=<dir>/usr/include/newlib.
cxx=${CXX:-arm-none-eabi-g++}
newlib=${NEWLIB_INCLUDE:-/usr/include/newlib}
[[ -f $newlib/sys/reent.h ]] || { echo "no newlib headers at $newlib (set NEWLIB_INCLUDE)" >&2; exit 2; }
args=(-std=gnu++20 -fsyntax-only -Wall -Wextra -Werror -Wno-error=cpp
  -D__XTENSA__=1 -D__XTENSA_EL__=1 -D__XTENSA_WINDOWED_ABI__=1 -DESP_PLATFORM -DIDF_VER=\"v5.x-syntax-check\" -D_GNU_SOURCE -D_POSIX_READER_WRITER_LOCKS
  -fno-exceptions -fno-rtti -DUWB_MCU_BUILD=1 -DUWB_SCALAR_FLOAT=1 -DUWB_MAX_ANCHORS=32
  -DEIGEN_NO_MALLOC -DEIGEN_NO_IO -isystem /usr/include/eigen3)
# nanopb's headers (Debian libnanopb-dev) sit among the host's in /usr/include: expose them alone.
mkdir -p "$tmp/pb"
for h in pb.h pb_common.h pb_encode.h pb_decode.h; do ln -s "/usr/include/$h" "$tmp/pb/$h"; done
args+=(-isystem "$tmp/pb")
if [[ -n ${UWB_SODIUM_DIR:-} ]]; then
  # The component's include order with LIBSODIUM_USE_MBEDTLS_SHA=n (upstream headers first): the
  # default (=y) puts port_include first, whose SHA wrappers need mbedTLS 3.x's headers.
  incs+=("$UWB_SODIUM_DIR/libsodium/src/libsodium/include" "$UWB_SODIUM_DIR/port_include")
fi
for d in "${incs[@]}"; do [[ -d $d ]] && args+=(-I"$d"); done
# Debian's newlib is 3.3, ESP-IDF v5 expects the 4.x of its toolchain: one declaration differs
# (_global_impure_ptr lost its const). A shim between ESP-IDF's sys/reent.h and newlib's renames
# newlib's copy so both parse.
mkdir -p "$tmp/shim/sys"
printf '%s\n' '#define _global_impure_ptr _newlib33_global_impure_ptr' '#include_next <sys/reent.h>' \
  '#undef _global_impure_ptr' > "$tmp/shim/sys/reent.h"
args+=(-isystem "$tmp/shim" -isystem "$newlib")

status=0
for src in "${sources[@]}"; do
  if "$cxx" "${args[@]}" "$src"; then
    echo "ok      ${src#"$root"/}"
  else
    echo "FAILED  ${src#"$root"/}"
    status=1
  fi
done
exit $status
