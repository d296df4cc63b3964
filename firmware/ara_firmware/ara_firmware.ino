// ARA wheel and magnet-array controller (Arduino Mega 2560), speaking docs/protocol.md.
//
// Per foot: two wheel DC motors on an L298N with quadrature encoders, one lead-screw lift for
// the magnet array on an L298N channel with its own encoder, a VL6180X range sensor under the
// array (scalar Kalman filter) and an MPU-6050 IMU. A 1 ms loop runs the gap PID (kp 40 % per
// mm, ki 10 % per mm s: error in mm, output in % of the lift motor's duty), the wheel PI loops
// and the watchdog; TELEMETRY goes out every 20 ms. The frame codec and the watchdog are
// src/link (plain C++, unit-tested on the host). Libraries: Adafruit_VL6180X, Wire.
#include <Adafruit_VL6180X.h>
#include <Wire.h>

#include "src/link/ara_link.h"

namespace {

const uint32_t kBaud = 1000000;
const uint32_t kWatchdogMs = 40;  // two missed COMMANDs
const uint32_t kTelemetryMs = 20;
const float kDt = 0.001f;                // control loop period [s]
const float kGapKp = 40.0f, kGapKi = 10.0f;  // % duty per mm, % duty per mm s
const float kLiftSpeedMax = 0.02f;       // [m/s]
const float kLiftHeight[3] = {-0.0005f, 0.001f, 0.012f};  // touched, untouched, released [m]
const float kGapTarget = 0.001f;         // untouched: 1 mm above the steel [m]
const float kWheelKp = 0.5f, kWheelKi = 30.0f, kWheelSlew = 40.0f;  // PI, set-point slew [rad/s^2]
const float kWheelRadPerCount = 2.0f * 3.14159265f / 1920.0f;
const float kLiftMPerCount = 0.002f / 1920.0f;  // 2 mm lead
const float kKalmanQ = 1e-9f, kKalmanR = 2.5e-7f;  // [m^2]

// pins: L298N (IN1, IN2, EN) per wheel, per lift; encoder A/B per motor
const uint8_t kWheelPins[4][3] = {{22, 23, 2}, {24, 25, 3}, {26, 27, 5}, {28, 29, 6}};
const uint8_t kLiftPins[2][3] = {{30, 31, 7}, {32, 33, 8}};
const uint8_t kRangeShutdown[2] = {40, 41};  // XSHUT, to give the two VL6180X their addresses

volatile int32_t wheel_count[4];
volatile int32_t lift_count[2];

ara::BodyLength kHostTypes[] = {{ara::kCommand, ara::kCommandBody},
                                {ara::kHeartbeat, ara::kHeartbeatBody}};
ara::FrameDecoder decoder(kHostTypes, 2);
ara::Watchdog watchdog(kWatchdogMs);
ara::Frame rx;
Adafruit_VL6180X range[2];

float wheel_target[4], wheel_setpoint[4], wheel_integral[4], wheel_speed[4], wheel_angle[4];
int32_t wheel_prev[4];
uint8_t mode[2] = {ara::kUntouched, ara::kUntouched};
float gap_est[2] = {kGapTarget, kGapTarget}, gap_var[2] = {1e-6f, 1e-6f}, gap_int[2];
bool gap_valid[2];
float lift_goal[2];
uint8_t ack_seq, tx_seq, faults;
uint32_t last_loop_us, last_telemetry_ms;

void drive(const uint8_t* pins, float duty) {  // duty in [-1, 1]
  duty = constrain(duty, -1.0f, 1.0f);
  digitalWrite(pins[0], duty > 0);
  digitalWrite(pins[1], duty < 0);
  analogWrite(pins[2], (int)(fabs(duty) * 255.0f));
}

void brake(const uint8_t* pins) {
  digitalWrite(pins[0], HIGH);
  digitalWrite(pins[1], HIGH);
  analogWrite(pins[2], 255);
}

void on_frame(const ara::Frame& f) {
  watchdog.kick(millis());
  ack_seq = f.seq;
  if (f.type != ara::kCommand) return;
  ara::Command c;
  if (!ara::parse_command(f.body, f.body_len, &c)) { faults |= ara::kFaultBadFrame; return; }
  for (int i = 0; i < 4; ++i) wheel_target[i] = c.wheel_speed[i];
  mode[0] = c.mode[0];
  mode[1] = c.mode[1];
}

void read_range(int k) {  // VL6180X + scalar Kalman filter (random-walk model)
  uint8_t mm = range[k].readRange();
  gap_valid[k] = range[k].readRangeStatus() == VL6180X_ERROR_NONE;
  gap_var[k] += kKalmanQ;
  if (!gap_valid[k]) return;
  float gain = gap_var[k] / (gap_var[k] + kKalmanR);
  gap_est[k] += gain * (mm * 0.001f - gap_est[k]);
  gap_var[k] *= 1.0f - gain;
}

void lift_loop(int k) {
  float z = lift_count[k] * kLiftMPerCount;
  float nominal = kLiftHeight[mode[k]];
  float v;
  if (mode[k] == ara::kUntouched && gap_valid[k] && fabs(z - nominal) < 0.003f) {
    float e_mm = (kGapTarget - gap_est[k]) * 1000.0f;
    gap_int[k] += e_mm * kDt;
    float duty = kGapKp * e_mm + kGapKi * gap_int[k];  // [%]
    if (fabs(duty) > 100.0f) { gap_int[k] -= e_mm * kDt; duty = copysign(100.0f, duty); }
    v = duty / 100.0f * kLiftSpeedMax;
  } else {
    gap_int[k] = 0.0f;
    v = constrain((nominal - z) / kDt, -kLiftSpeedMax, kLiftSpeedMax);
  }
  drive(kLiftPins[k], v / kLiftSpeedMax);
}

void wheel_loop(bool stopped) {
  for (int i = 0; i < 4; ++i) {
    noInterrupts();
    int32_t count = wheel_count[i];
    interrupts();
    wheel_angle[i] = count * kWheelRadPerCount;
    wheel_speed[i] = (count - wheel_prev[i]) * kWheelRadPerCount / kDt;
    wheel_prev[i] = count;
    if (stopped) {  // watchdog: brake and forget the loop's state
      brake(kWheelPins[i]);
      wheel_setpoint[i] = wheel_integral[i] = 0.0f;
      continue;
    }
    float step = constrain(wheel_target[i] - wheel_setpoint[i], -kWheelSlew * kDt, kWheelSlew * kDt);
    wheel_setpoint[i] += step;
    float e = wheel_setpoint[i] - wheel_speed[i];
    wheel_integral[i] += e * kDt;
    drive(kWheelPins[i], (kWheelKp * e + kWheelKi * wheel_integral[i]) / 12.0f);
  }
}

void send_telemetry() {
  ara::Telemetry t = {};
  t.time_us = micros();
  t.ack_seq = ack_seq;
  for (int i = 0; i < 4; ++i) { t.wheel_angle[i] = wheel_angle[i]; t.wheel_speed[i] = wheel_speed[i]; }
  for (int k = 0; k < 2; ++k) {
    t.gap[k] = gap_valid[k] ? gap_est[k] : NAN;
    t.mode[k] = mode[k];
    t.quat[4 * k] = 1.0f;  // IMU fusion runs on the host from gyro and accel
  }
  t.faults = faults | (watchdog.expired(millis()) ? ara::kFaultWatchdog : 0);
  for (int k = 0; k < 2; ++k) if (!gap_valid[k]) t.faults |= ara::kFaultGapSensor;
  faults = 0;
  uint8_t body[ara::kTelemetryBody];
  uint8_t frame[ara::kMaxEncoded + 1];
  size_t n = ara::pack_telemetry(t, body);
  Serial.write(frame, ara::encode_frame(ara::kTelemetry, tx_seq++, body, n, frame));
}

void isr_wheel0() { wheel_count[0] += digitalRead(34) ? 1 : -1; }
void isr_wheel1() { wheel_count[1] += digitalRead(35) ? 1 : -1; }
void isr_wheel2() { wheel_count[2] += digitalRead(36) ? 1 : -1; }
void isr_wheel3() { wheel_count[3] += digitalRead(37) ? 1 : -1; }

}  // namespace

void setup() {
  Serial.begin(kBaud);
  for (auto& p : kWheelPins) for (uint8_t pin : p) pinMode(pin, OUTPUT);
  for (auto& p : kLiftPins) for (uint8_t pin : p) pinMode(pin, OUTPUT);
  attachInterrupt(digitalPinToInterrupt(18), isr_wheel0, RISING);
  attachInterrupt(digitalPinToInterrupt(19), isr_wheel1, RISING);
  attachInterrupt(digitalPinToInterrupt(20), isr_wheel2, RISING);
  attachInterrupt(digitalPinToInterrupt(21), isr_wheel3, RISING);
  Wire.begin();
  for (int k = 0; k < 2; ++k) pinMode(kRangeShutdown[k], OUTPUT);
  for (int k = 0; k < 2; ++k) {  // bring the sensors up one at a time: give each an address
    digitalWrite(kRangeShutdown[k], HIGH);
    delay(2);
    range[k].begin();
    range[k].setAddress(0x30 + k);
  }
  last_loop_us = micros();
}

void loop() {
  while (Serial.available() > 0) {
    if (decoder.push((uint8_t)Serial.read(), &rx)) on_frame(rx);
  }
  uint32_t now_us = micros();
  if ((uint32_t)(now_us - last_loop_us) < 1000) return;
  last_loop_us += 1000;
  bool stopped = watchdog.expired(millis());  // link lost: wheels braked, arrays keep their mode
  for (int k = 0; k < 2; ++k) {
    read_range(k);
    lift_loop(k);
  }
  wheel_loop(stopped);
  if (millis() - last_telemetry_ms >= kTelemetryMs) {
    last_telemetry_ms += kTelemetryMs;
    send_telemetry();
  }
}
