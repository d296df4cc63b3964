// ST VL6180X time-of-flight range sensor on I2C (Wire), non-blocking.
//
// `begin()` checks the part, loads ST's required settings (application note AN4545, "SR03"
// table), moves it to its own address and starts continuous ranging every 10 ms. `poll()` is
// one short I2C exchange that returns true when a new sample was read: the 1 ms loop never
// waits for a conversion (a single-shot read blocks for several ms).
#pragma once

#include <stdint.h>

namespace ara {

class Vl6180x {
 public:
  static const uint8_t kDefaultAddress = 0x29;

  // The sensor must be the only one at the default address (the others held in reset).
  bool begin(uint8_t address);
  // True when a new sample was read: range_mm [mm] and status (0 = valid; ST's error codes).
  bool poll(uint8_t* range_mm, uint8_t* status);
  uint8_t address() const { return address_; }

 private:
  bool write8(uint16_t reg, uint8_t value);
  bool read8(uint16_t reg, uint8_t* value);
  uint8_t address_ = kDefaultAddress;
};

}  // namespace ara
