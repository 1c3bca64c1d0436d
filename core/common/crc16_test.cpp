#include "core/common/crc16.h"

#include <gtest/gtest.h>

namespace uwb {
namespace {

TEST(Crc16CcittFalse, CatalogueCheckValueAndEdges) {
  const char* check = "123456789";  // the CRC catalogue's check input
  EXPECT_EQ(Crc16CcittFalse(reinterpret_cast<const uint8_t*>(check), 9), 0x29B1);
  EXPECT_EQ(Crc16CcittFalse(nullptr, 0), 0xFFFF);  // the initial value, no final XOR
  const uint8_t a[] = {'A'};
  EXPECT_EQ(Crc16CcittFalse(a, 1), 0xB915);
}

}  // namespace
}  // namespace uwb
