// Implementation of mpu6050.h. Register map: InvenSense MPU-6000/6050 register map, rev. 4.2.
#include "mpu6050.h"

#include <Arduino.h>
#include <Wire.h>

namespace ara {

namespace {
const uint8_t kConfig = 0x1A;       // DLPF_CFG in bits 2:0
const uint8_t kGyroConfig = 0x1B;   // FS_SEL in bits 4:3
const uint8_t kAccelConfig = 0x1C;  // AFS_SEL in bits 4:3
const uint8_t kAccelXoutH = 0x3B;   // accel x, y, z, temperature, gyro x, y, z: int16 big-endian
const uint8_t kPowerManagement1 = 0x6B;
const uint8_t kWhoAmI = 0x75;  // reads 0x68 whatever AD0 is
const float kGyroRadPerLsb = 3.14159265f / 180.0f / 65.5f;  // FS_SEL 1: 65.5 LSB per deg/s
const float kAccelMs2PerLsb = 9.80665f / 8192.0f;           // AFS_SEL 1: 8192 LSB per g
}  // namespace

bool Mpu6050::write8(uint8_t reg, uint8_t value) {
  Wire.beginTransmission(address_);
  Wire.write(reg);
  Wire.write(value);
  return Wire.endTransmission() == 0;
}

bool Mpu6050::begin(uint8_t address) {
  address_ = address;
  Wire.beginTransmission(address_);
  Wire.write(kWhoAmI);
  if (Wire.endTransmission(false) != 0 || Wire.requestFrom(address_, (uint8_t)1) != 1) return false;
  if ((Wire.read() & 0x7E) != 0x68) return false;
  return write8(kPowerManagement1, 0x01)  // awake, clock from the x gyro's PLL
         && write8(kConfig, 0x03) && write8(kGyroConfig, 1 << 3) && write8(kAccelConfig, 1 << 3);
}

bool Mpu6050::read(float gyro[3], float accel[3]) {
  Wire.beginTransmission(address_);
  Wire.write(kAccelXoutH);
  if (Wire.endTransmission(false) != 0) return false;
  if (Wire.requestFrom(address_, (uint8_t)14) != 14) return false;
  int16_t raw[7];
  for (int i = 0; i < 7; ++i) {
    uint8_t hi = (uint8_t)Wire.read();
    uint8_t lo = (uint8_t)Wire.read();
    raw[i] = (int16_t)((hi << 8) | lo);
  }
  for (int i = 0; i < 3; ++i) {
    accel[i] = raw[i] * kAccelMs2PerLsb;
    gyro[i] = raw[4 + i] * kGyroRadPerLsb;
  }
  return true;
}

}  // namespace ara
