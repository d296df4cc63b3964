// InvenSense MPU-6050 gyro and accelerometer on I2C (Wire): one 14-byte burst read per sample.
#pragma once

#include <stdint.h>

namespace ara {

class Mpu6050 {
 public:
  // address 0x68 (AD0 low) or 0x69 (AD0 high). +-500 deg/s, +-4 g, 44 Hz digital low-pass.
  bool begin(uint8_t address);
  // gyro [rad/s] and specific force [m/s^2] in the sensor frame; false on an I2C error.
  bool read(float gyro[3], float accel[3]);

 private:
  bool write8(uint8_t reg, uint8_t value);
  uint8_t address_ = 0x68;
};

}  // namespace ara
