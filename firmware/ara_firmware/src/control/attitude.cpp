// Implementation of attitude.h.
#include "attitude.h"

#include <math.h>

namespace ara {

namespace {
const float kGravity = 9.80665f;
}

void Attitude::reset() {
  q[0] = 1.0f;
  q[1] = q[2] = q[3] = 0.0f;
  integral[0] = integral[1] = integral[2] = 0.0f;
}

bool Attitude::align(const float accel[3]) {
  float norm = sqrtf(accel[0] * accel[0] + accel[1] * accel[1] + accel[2] * accel[2]);
  if (!(norm > 0.0f) || fabsf(norm - kGravity) >= g_tolerance_ * kGravity) return false;
  float ax = accel[0] / norm, ay = accel[1] / norm, az = accel[2] / norm;
  // the smallest rotation taking the foot's measured up (a) onto world up: axis a x z, angle
  // acos(az); as a quaternion (1 + az, a x z) normalised (a = -z, upside down: about x)
  float w = 1.0f + az, x = ay, y = -ax, z = 0.0f;
  float n = sqrtf(w * w + x * x + y * y);
  if (n < 1e-6f) {
    w = 0.0f;
    x = 1.0f;
    y = 0.0f;
    n = 1.0f;
  }
  q[0] = w / n;
  q[1] = x / n;
  q[2] = y / n;
  q[3] = z;
  return true;
}

void Attitude::update(const float gyro[3], const float accel[3], float dt) {
  float w = q[0], x = q[1], y = q[2], z = q[3];
  float wx = gyro[0], wy = gyro[1], wz = gyro[2];
  float norm = sqrtf(accel[0] * accel[0] + accel[1] * accel[1] + accel[2] * accel[2]);
  if (norm > 0.0f && fabsf(norm - kGravity) < g_tolerance_ * kGravity) {
    float ax = accel[0] / norm, ay = accel[1] / norm, az = accel[2] / norm;
    // world up in the foot frame: the third row of R(q), R taking foot to world
    float vx = 2.0f * (x * z - w * y);
    float vy = 2.0f * (y * z + w * x);
    float vz = w * w - x * x - y * y + z * z;
    // rotation that takes the estimate onto the measurement
    float ex = ay * vz - az * vy, ey = az * vx - ax * vz, ez = ax * vy - ay * vx;
    if (ex * ex + ey * ey + ez * ez < band_ * band_) {
      integral[0] += ki_ * ex * dt;
      integral[1] += ki_ * ey * dt;
      integral[2] += ki_ * ez * dt;
    }
    wx += kp_ * ex + integral[0];
    wy += kp_ * ey + integral[1];
    wz += kp_ * ez + integral[2];
  }
  // q <- q + dt/2 q (x) (0, w)
  float h = 0.5f * dt;
  q[0] = w + h * (-x * wx - y * wy - z * wz);
  q[1] = x + h * (w * wx + y * wz - z * wy);
  q[2] = y + h * (w * wy - x * wz + z * wx);
  q[3] = z + h * (w * wz + x * wy - y * wx);
  float n = sqrtf(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (int i = 0; i < 4; ++i) q[i] /= n;
}

}  // namespace ara
