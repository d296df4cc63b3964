// Implementation of vl6180x.h. Register map and required settings: ST VL6180X datasheet and
// application note AN4545.
#include "vl6180x.h"

#include <Arduino.h>
#include <Wire.h>

namespace ara {

namespace {

// registers (16-bit addresses, big-endian on the wire)
const uint16_t kModelId = 0x000;             // reads 0xB4
const uint16_t kModeGpio1 = 0x011;
const uint16_t kInterruptConfig = 0x014;
const uint16_t kInterruptClear = 0x015;
const uint16_t kFreshOutOfReset = 0x016;
const uint16_t kRangeStart = 0x018;          // bit 0 start/stop, bit 1 continuous
const uint16_t kRangeIntermeasurement = 0x01B;  // units of 10 ms, 0 = 10 ms
const uint16_t kRangeMaxConvergence = 0x01C;    // [ms]
const uint16_t kRangeVhvRecalibrate = 0x02E;
const uint16_t kRangeVhvRepeatRate = 0x031;
const uint16_t kRangeStatus = 0x04D;           // bits 7:4 error code
const uint16_t kInterruptStatus = 0x04F;       // bits 2:0 range: 4 = new sample ready
const uint16_t kRangeValue = 0x062;            // [mm]
const uint16_t kAveragingPeriod = 0x10A;
const uint16_t kDeviceAddress = 0x212;

struct Setting {
  uint16_t reg;
  uint8_t value;
};

// AN4545's required private settings, written once after each power-up
const Setting kRequired[] = {
    {0x0207, 0x01}, {0x0208, 0x01}, {0x0096, 0x00}, {0x0097, 0xFD}, {0x00E3, 0x00},
    {0x00E4, 0x04}, {0x00E5, 0x02}, {0x00E6, 0x01}, {0x00E7, 0x03}, {0x00F5, 0x02},
    {0x00D9, 0x05}, {0x00DB, 0xCE}, {0x00DC, 0x03}, {0x00DD, 0xF8}, {0x009F, 0x00},
    {0x00A3, 0x3C}, {0x00B7, 0x00}, {0x00BB, 0x3C}, {0x00B2, 0x09}, {0x00CA, 0x09},
    {0x0198, 0x01}, {0x01B0, 0x17}, {0x01AD, 0x00}, {0x00FF, 0x05}, {0x0100, 0x05},
    {0x0199, 0x05}, {0x01A6, 0x1B}, {0x01AC, 0x3E}, {0x01A7, 0x1F}, {0x0030, 0x00}};

// ours: a 1 mm air gap is a very short range; convergence is fast, so a sample every 10 ms
const Setting kRanging[] = {
    {kModeGpio1, 0x10},             // GPIO1: interrupt output, active low
    {kAveragingPeriod, 0x30},       // ST's recommended averaging period
    {kRangeVhvRepeatRate, 0xFF},    // temperature recalibration every 255 measurements
    {kRangeVhvRecalibrate, 0x01},   // calibrate once now
    {kRangeMaxConvergence, 0x04},   // [ms]: 4 + averaging 4.4 ms fits the 10 ms period
    {kRangeIntermeasurement, 0x00}, // every 10 ms
    {kInterruptConfig, 0x04},       // range: new sample ready
};

}  // namespace

bool Vl6180x::write8(uint16_t reg, uint8_t value) {
  Wire.beginTransmission(address_);
  Wire.write((uint8_t)(reg >> 8));
  Wire.write((uint8_t)(reg & 0xFF));
  Wire.write(value);
  return Wire.endTransmission() == 0;
}

bool Vl6180x::read8(uint16_t reg, uint8_t* value) {
  Wire.beginTransmission(address_);
  Wire.write((uint8_t)(reg >> 8));
  Wire.write((uint8_t)(reg & 0xFF));
  if (Wire.endTransmission(false) != 0) return false;  // repeated start
  if (Wire.requestFrom(address_, (uint8_t)1) != 1) return false;
  *value = (uint8_t)Wire.read();
  return true;
}

bool Vl6180x::begin(uint8_t address) {
  address_ = kDefaultAddress;
  uint8_t id = 0, fresh = 0;
  if (!read8(kModelId, &id) || id != 0xB4) return false;
  if (!read8(kFreshOutOfReset, &fresh)) return false;
  if (fresh & 0x01) {
    for (const Setting& s : kRequired)
      if (!write8(s.reg, s.value)) return false;
    if (!write8(kFreshOutOfReset, 0x00)) return false;
  }
  if (!write8(kDeviceAddress, address & 0x7F)) return false;
  address_ = address & 0x7F;
  for (const Setting& s : kRanging)
    if (!write8(s.reg, s.value)) return false;
  if (!write8(kInterruptClear, 0x07)) return false;
  return write8(kRangeStart, 0x03);  // continuous ranging
}

bool Vl6180x::poll(uint8_t* range_mm, uint8_t* status) {
  uint8_t irq = 0;
  if (!read8(kInterruptStatus, &irq) || (irq & 0x07) != 0x04) return false;
  uint8_t mm = 0, st = 0;
  if (!read8(kRangeValue, &mm) || !read8(kRangeStatus, &st)) return false;
  write8(kInterruptClear, 0x07);
  *range_mm = mm;
  *status = st >> 4;
  return true;
}

}  // namespace ara
