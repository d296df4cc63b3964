// C ABI over src/control for the host test suite (loaded with ctypes); not part of the sketch.
#include "../ara_firmware/src/control/attitude.h"
#include "../ara_firmware/src/control/quadrature.h"

#include <stddef.h>
#include <stdint.h>

using namespace ara;

extern "C" {

void* ara_attitude_new(float kp, float ki) { return new Attitude(kp, ki); }
void ara_attitude_free(void* a) { delete static_cast<Attitude*>(a); }
// n samples in a row: gyro and accel are (n, 3)
void ara_attitude_update(void* a, const float* gyro, const float* accel, float dt, size_t n) {
  for (size_t i = 0; i < n; ++i) static_cast<Attitude*>(a)->update(gyro + 3 * i, accel + 3 * i, dt);
}
bool ara_attitude_align(void* a, const float* accel) { return static_cast<Attitude*>(a)->align(accel); }
void ara_attitude_q(void* a, float* q) {
  for (int i = 0; i < 4; ++i) q[i] = static_cast<Attitude*>(a)->q[i];
}

// Feed (A | B << 1) states to a decoder reset on states[0]; returns the count.
int32_t ara_quadrature_run(const uint8_t* states, size_t n, uint16_t* errors) {
  Quadrature q;
  q.reset(n ? states[0] : 0);
  for (size_t i = 1; i < n; ++i) q.update(states[i]);
  *errors = q.errors;
  return q.count;
}
}
