// x4 quadrature decoding of one encoder, fed its (A, B) state on every edge (pin-change ISR).
// Plain C++ (no Arduino headers): unit-tested on the host (tests/firmware/test_firmware_control.py).
#pragma once

#include <stdint.h>

namespace ara {

// The state is A | B << 1. Forward (A leading B) runs 0 -> 1 -> 3 -> 2 -> 0, one count a step;
// backward the other way. A jump of two steps (both pins changed between two interrupts) cannot
// be told forward from backward: it counts nothing and is an error.
const int8_t kQuadratureStep[16] = {
    0, +1, -1, 0,   // from 0
    -1, 0, 0, +1,   // from 1
    +1, 0, 0, -1,   // from 2
    0, -1, +1, 0};  // from 3

struct Quadrature {
  uint8_t state = 0;
  int32_t count = 0;
  uint16_t errors = 0;  // missed edges (saturating)

  void reset(uint8_t now) {
    state = now & 3;
    count = 0;
    errors = 0;
  }
  void update(uint8_t now) {
    now &= 3;
    int8_t step = kQuadratureStep[(state << 2) | now];
    if (step == 0 && now != state && errors != 0xFFFF) ++errors;
    count += step;
    state = now;
  }
};

}  // namespace ara
