// ARA wheel and magnet-array controller (Arduino Mega 2560), speaking docs/protocol.md.
//
// Per foot: two wheel DC motors on an L298N with quadrature encoders, one lead-screw lift for
// the magnet array on an L298N channel with its own encoder, a VL6180X range sensor under the
// array (scalar Kalman filter), a force sensor in the array's face and an MPU-6050 IMU.
//
// A 1 ms loop runs the gap PID (kp 40 % per mm, ki 10 % per mm s: error in mm, output in % of
// the lift motor's duty), the wheel PI loops and the watchdog; TELEMETRY goes out every 20 ms.
// The I2C bus does one short exchange per tick, in turn: range front, range rear, IMU front,
// IMU rear (each sensor every 4 ms; the range sensors sample every 10 ms in continuous mode).
//
// Safety:
// - link watchdog (src/link, HostLink): 40 ms without a valid host frame brakes the wheels until
//   the next valid COMMAND; the arrays keep their mode (link loss never releases a foot); a
//   command that would release both arrays is refused like a corrupt frame;
// - a hung I2C bus times out after 2 ms (Wire's timeout) instead of freezing the loop;
// - the AVR's hardware watchdog resets the board if the loop stalls for 60 ms. After a reset the
//   motor pins are inputs (the L298N enables need pull-downs: the motors stop) and the lead screws
//   are self-locking: each array stays where it was;
// - a lift is not driven until it has been referenced: at start-up the robot stands on steel and
//   the array's height is taken from its range sensor (the lift encoders are incremental).
//
// The frame codec and watchdog (src/link), the quadrature decoder and the attitude filter
// (src/control) are plain C++, unit-tested on the host; the drivers (src/sensors) use Wire.
// Build: `make firmware` (avr-g++ with the Debian Arduino core) or the Arduino IDE.
#include <Wire.h>
#include <avr/interrupt.h>
#include <avr/wdt.h>

#include "src/control/attitude.h"
#include "src/control/quadrature.h"
#include "src/link/ara_link.h"
#include "src/sensors/mpu6050.h"
#include "src/sensors/vl6180x.h"

namespace {

const uint32_t kBaud = 1000000;
const uint32_t kWatchdogMs = 40;  // two missed COMMANDs
const uint32_t kTelemetryMs = 20;
const uint32_t kLoopUs = 1000;
const float kDt = 0.001f;                                  // control loop period [s]
const float kGapKp = 40.0f, kGapKi = 10.0f;                // % duty per mm, % duty per mm s
const float kLiftSpeedMax = 0.02f;                         // [m/s]
const float kLiftHeight[3] = {-0.0005f, 0.001f, 0.012f};  // touched, untouched, released [m]
const float kGapTarget = 0.001f;                           // untouched: 1 mm above the steel
const float kGapLoopMax = 0.01f;       // the gap loop runs below this gap [m]
const float kWheelKp = 0.5f, kWheelKi = 30.0f, kWheelSlew = 40.0f;  // PI; slew [rad/s^2]
const float kWheelVolts = 12.0f;       // supply: the PI's output in V over this is the duty
const float kWheelRadPerCount = 2.0f * 3.14159265f / 1920.0f;  // x4 quadrature counts
const float kLiftMPerCount = 0.002f / 1920.0f;                 // 2 mm lead
const float kKalmanQ = 1e-9f, kKalmanR = 2.5e-7f;              // [m^2]
const float kRangeInsetM = 0.0005f;    // the range sensor sits 0.5 mm inside the array's face
const uint32_t kRangeStaleMs = 50;     // no valid sample for this long: no gap reading
const uint8_t kReferenceSamples = 20;  // valid range samples before a lift is referenced
const float kForceNPerCount = 2.5f;    // force sensor calibration (per robot) [N per ADC count]
const uint32_t kImuRateUs = 4000;      // each IMU is read every 4th tick

// pins: L298N (IN1, IN2, EN/PWM) per wheel (FL, FR, RL, RR) and per lift (front, rear)
const uint8_t kWheelPins[4][3] = {{22, 23, 2}, {24, 25, 3}, {26, 27, 5}, {28, 29, 6}};
const uint8_t kLiftPins[2][3] = {{30, 31, 7}, {32, 33, 8}};
// encoders on pin-change interrupts (pins 20/21 are I2C): wheel i on A(8+2i) = A, A(9+2i) = B,
// port K bits 2i, 2i+1; lift k on pins 53-2k (A) and 52-2k (B), port B bits 2k, 2k+1
const uint8_t kWheelEncoderPins[8] = {A8, A9, A10, A11, A12, A13, A14, A15};
const uint8_t kLiftEncoderPins[4] = {53, 52, 51, 50};
const uint8_t kRangeShutdown[2] = {40, 41};  // XSHUT: bring the VL6180X up one at a time
const uint8_t kRangeAddress[2] = {0x30, 0x31};
const uint8_t kImuAddress[2] = {0x68, 0x69};  // AD0 low on the front foot, high on the rear
const uint8_t kForcePins[2] = {A0, A1};

ara::Quadrature wheel_enc[4], lift_enc[2];  // written by the ISRs: read with interrupts off

ara::HostLink host(kWatchdogMs);  // frames, watchdog, the applied command (src/link)

ara::Vl6180x range[2];
ara::Mpu6050 imu[2];
ara::Attitude attitude[2];
bool range_ok[2], imu_ok[2], imu_aligned[2];
float gyro[2][3], accel[2][3];

float wheel_setpoint[4], wheel_integral[4], wheel_speed[4], wheel_angle[4];
int32_t wheel_prev[4];
float gap_est[2] = {kGapTarget, kGapTarget}, gap_var[2] = {1e-6f, 1e-6f}, gap_int[2];
uint32_t gap_valid_ms[2];
bool gap_seen[2];
uint8_t gap_samples[2];
bool lift_referenced[2];
float lift_offset[2];  // lift height = count * kLiftMPerCount + offset [m]
int16_t force_tare[2];
float force_n[2];
uint8_t tx_seq;
uint32_t last_loop_us, last_telemetry_ms, tick;

int32_t read_count(const ara::Quadrature& q) {
  noInterrupts();
  int32_t c = q.count;
  interrupts();
  return c;
}

void drive(const uint8_t* pins, float duty) {  // duty in [-1, 1]
  duty = constrain(duty, -1.0f, 1.0f);
  digitalWrite(pins[0], duty > 0);
  digitalWrite(pins[1], duty < 0);
  analogWrite(pins[2], (int)(fabs(duty) * 255.0f));
}

void brake(const uint8_t* pins) {  // both low sides on: the motor is shorted
  digitalWrite(pins[0], HIGH);
  digitalWrite(pins[1], HIGH);
  analogWrite(pins[2], 255);
}

void coast(const uint8_t* pins) {
  analogWrite(pins[2], 0);
  digitalWrite(pins[0], LOW);
  digitalWrite(pins[1], LOW);
}

bool gap_valid(int k) { return gap_seen[k] && millis() - gap_valid_ms[k] < kRangeStaleMs; }

void poll_range(int k) {  // Kalman update on a new valid sample (random-walk model)
  uint8_t mm, status;
  if (!range_ok[k] || !range[k].poll(&mm, &status) || status != 0) return;
  float z = mm * 0.001f - kRangeInsetM;
  float gain = gap_var[k] / (gap_var[k] + kKalmanR);
  gap_est[k] += gain * (z - gap_est[k]);
  gap_var[k] *= 1.0f - gain;
  gap_valid_ms[k] = millis();
  gap_seen[k] = true;
  if (!lift_referenced[k] && ++gap_samples[k] >= kReferenceSamples) {
    // the array's height above the steel is its gap: that fixes the encoder's zero
    lift_offset[k] = gap_est[k] - read_count(lift_enc[k]) * kLiftMPerCount;
    lift_referenced[k] = true;
  }
}

void poll_imu(int k) {
  if (!imu_ok[k] || !imu[k].read(gyro[k], accel[k])) return;
  if (!imu_aligned[k]) {  // the first resting sample sets roll and pitch outright
    imu_aligned[k] = attitude[k].align(accel[k]);
    return;
  }
  attitude[k].update(gyro[k], accel[k], kImuRateUs * 1e-6f);
}

void read_force(int k) {
  int16_t counts = (int16_t)analogRead(kForcePins[k]) - force_tare[k];
  force_n[k] = counts > 0 ? counts * kForceNPerCount : 0.0f;
}

void lift_loop(int k) {
  if (!lift_referenced[k]) {  // height unknown: do not move the array (the lead screw holds it)
    coast(kLiftPins[k]);
    return;
  }
  float z = read_count(lift_enc[k]) * kLiftMPerCount + lift_offset[k];
  uint8_t mode = host.command().mode[k];
  float nominal = kLiftHeight[mode];
  float v;
  bool gap_loop = mode == ara::kUntouched && gap_valid(k) && gap_est[k] < kGapLoopMax &&
                  fabs(z - nominal) < 0.003f;
  if (gap_loop) {
    float e_mm = (kGapTarget - gap_est[k]) * 1000.0f;
    gap_int[k] += e_mm * kDt;
    float duty = kGapKp * e_mm + kGapKi * gap_int[k];  // [%]
    if (fabs(duty) > 100.0f) {  // saturated: no wind-up
      gap_int[k] -= e_mm * kDt;
      duty = copysign(100.0f, duty);
    }
    v = duty / 100.0f * kLiftSpeedMax;
  } else {
    gap_int[k] = 0.0f;
    v = constrain((nominal - z) / kDt, -kLiftSpeedMax, kLiftSpeedMax);
  }
  drive(kLiftPins[k], v / kLiftSpeedMax);
}

void wheel_loop(bool stopped) {
  for (int i = 0; i < 4; ++i) {
    int32_t count = read_count(wheel_enc[i]);
    wheel_angle[i] = count * kWheelRadPerCount;
    wheel_speed[i] = (count - wheel_prev[i]) * kWheelRadPerCount / kDt;
    wheel_prev[i] = count;
    if (stopped) {  // watchdog: brake and forget the loop's state
      brake(kWheelPins[i]);
      wheel_setpoint[i] = wheel_integral[i] = 0.0f;
      continue;
    }
    float target = host.command().wheel_speed[i];
    float step = constrain(target - wheel_setpoint[i], -kWheelSlew * kDt, kWheelSlew * kDt);
    wheel_setpoint[i] += step;
    float e = wheel_setpoint[i] - wheel_speed[i];
    wheel_integral[i] += e * kDt;
    drive(kWheelPins[i], (kWheelKp * e + kWheelKi * wheel_integral[i]) / kWheelVolts);
  }
}

void send_telemetry() {
  ara::Telemetry t = {};
  t.time_us = micros();
  t.ack_seq = host.ack_seq();
  for (int i = 0; i < 4; ++i) {
    t.wheel_angle[i] = wheel_angle[i];
    t.wheel_speed[i] = wheel_speed[i];
  }
  for (int k = 0; k < 2; ++k) {
    t.gap[k] = gap_valid(k) ? gap_est[k] : NAN;
    t.force[k] = force_n[k];
    t.mode[k] = host.command().mode[k];
    for (int j = 0; j < 4; ++j) t.quat[4 * k + j] = attitude[k].q[j];
    for (int j = 0; j < 3; ++j) {
      t.gyro[3 * k + j] = gyro[k][j];
      t.accel[3 * k + j] = accel[k][j];
    }
  }
  t.faults = host.take_faults() | (host.tripped() ? ara::kFaultWatchdog : 0);
  for (int k = 0; k < 2; ++k)
    if (!gap_valid(k)) t.faults |= ara::kFaultGapSensor;
  if (Wire.getWireTimeoutFlag()) {  // the bus hung and was reset: this period's readings suspect
    Wire.clearWireTimeoutFlag();
    t.faults |= ara::kFaultGapSensor;
  }
  uint8_t body[ara::kTelemetryBody];
  uint8_t frame[ara::kMaxEncoded + 1];
  size_t n = ara::pack_telemetry(t, body);
  Serial.write(frame, ara::encode_frame(ara::kTelemetry, tx_seq++, body, n, frame));
}

}  // namespace

ISR(PCINT2_vect) {  // port K: the wheel encoders
  uint8_t pins = PINK;
  for (uint8_t i = 0; i < 4; ++i) wheel_enc[i].update(pins >> (2 * i));
}

ISR(PCINT0_vect) {  // port B bits 0-3: the lift encoders
  uint8_t pins = PINB;
  for (uint8_t k = 0; k < 2; ++k) lift_enc[k].update(pins >> (2 * k));
}

void setup() {
  MCUSR = 0;
  wdt_disable();
  Serial.begin(kBaud);
  for (auto& p : kWheelPins) {
    for (uint8_t pin : p) pinMode(pin, OUTPUT);
    brake(p);  // the watchdog starts tripped: no wheel turns before the first COMMAND
  }
  for (auto& p : kLiftPins) {
    for (uint8_t pin : p) pinMode(pin, OUTPUT);
    coast(p);
  }
  for (uint8_t pin : kWheelEncoderPins) pinMode(pin, INPUT_PULLUP);
  for (uint8_t pin : kLiftEncoderPins) pinMode(pin, INPUT_PULLUP);
  for (uint8_t i = 0; i < 4; ++i) wheel_enc[i].reset(PINK >> (2 * i));
  for (uint8_t k = 0; k < 2; ++k) lift_enc[k].reset(PINB >> (2 * k));
  PCMSK2 = 0xFF;  // PCINT16-23
  PCMSK0 = 0x0F;  // PCINT0-3
  PCIFR = (1 << PCIF2) | (1 << PCIF0);
  PCICR |= (1 << PCIE2) | (1 << PCIE0);

  Wire.begin();
  Wire.setClock(400000);
  Wire.setWireTimeout(2000, true);  // [us]; reset the bus on a timeout
  for (int k = 0; k < 2; ++k) {
    pinMode(kRangeShutdown[k], OUTPUT);
    digitalWrite(kRangeShutdown[k], LOW);
  }
  delay(2);
  for (int k = 0; k < 2; ++k) {  // one at a time out of reset, each moved to its own address
    digitalWrite(kRangeShutdown[k], HIGH);
    delay(2);
    range_ok[k] = range[k].begin(kRangeAddress[k]);
    imu_ok[k] = imu[k].begin(kImuAddress[k]);
  }
  for (int k = 0; k < 2; ++k) {  // the arrays hover at power-up: nothing presses on the sensors
    int32_t sum = 0;
    for (int i = 0; i < 16; ++i) sum += analogRead(kForcePins[k]);
    force_tare[k] = (int16_t)(sum / 16);
  }
  wdt_enable(WDTO_60MS);
  last_loop_us = micros();
  last_telemetry_ms = millis();
}

void loop() {
  wdt_reset();
  while (Serial.available() > 0) host.push((uint8_t)Serial.read(), millis());
  uint32_t now_us = micros();
  if ((uint32_t)(now_us - last_loop_us) < kLoopUs) return;
  // one tick per ms; after a stall (a long telemetry write) skip ahead rather than burst
  last_loop_us = (uint32_t)(now_us - last_loop_us) > 5 * kLoopUs ? now_us : last_loop_us + kLoopUs;
  ++tick;
  bool stopped = host.poll(millis());  // link lost: wheels braked, arrays keep their mode
  for (int k = 0; k < 2; ++k) {  // the gap estimate's prediction step, every tick
    gap_var[k] += kKalmanQ;
  }
  switch (tick & 3) {  // one I2C exchange per tick
    case 0: poll_range(0); break;
    case 1: poll_range(1); break;
    case 2: poll_imu(0); break;
    default: poll_imu(1); break;
  }
  read_force(tick & 1);
  for (int k = 0; k < 2; ++k) lift_loop(k);
  wheel_loop(stopped);
  if (millis() - last_telemetry_ms >= kTelemetryMs) {
    last_telemetry_ms += kTelemetryMs;
    send_telemetry();
  }
}
