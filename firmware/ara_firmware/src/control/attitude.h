// Foot attitude from its MPU-6050: a Mahony complementary filter on the unit quaternion.
// Plain C++ (no Arduino headers): unit-tested on the host (tests/firmware/test_firmware_control.py).
//
// The gyro rate is integrated; the accelerometer's specific force, when its magnitude is close to
// g (the foot not accelerating), pulls roll and pitch toward gravity with a PI correction. Yaw
// has no reference (a magnetometer is useless on a steel bridge): it is the integrated gyro and
// drifts with the gyro bias; the host fuses it with wheel odometry. The integral term (the gyro
// bias) learns only while the error is small (under `band` rad), so a large initial error, which
// `align()` avoids anyway, is not wound up into a bias that then takes minutes to unlearn.
#pragma once

namespace ara {

class Attitude {
 public:
  Attitude(float kp = 2.0f, float ki = 0.05f, float g_tolerance = 0.15f, float band = 0.05f)
      : kp_(kp), ki_(ki), g_tolerance_(g_tolerance), band_(band) {}

  // gyro [rad/s] and specific force [m/s^2], both in the foot frame; dt [s].
  void update(const float gyro[3], const float accel[3], float dt);
  // Roll and pitch straight from a resting foot's specific force (the heading: that of the
  // smallest rotation from level), for the first sample.
  // False (nothing changed) if the reading is not about 1 g.
  bool align(const float accel[3]);
  void reset();

  float q[4] = {1.0f, 0.0f, 0.0f, 0.0f};  // foot to world, (w, x, y, z)
  float integral[3] = {0.0f, 0.0f, 0.0f};  // the integral term: minus the gyro bias [rad/s]

 private:
  float kp_, ki_, g_tolerance_, band_;
};

}  // namespace ara
