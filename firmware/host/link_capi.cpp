// C ABI over ara_link for the host test suite (loaded with ctypes); not part of the sketch.
#include "../ara_firmware/src/link/ara_link.h"

#include <string.h>

using namespace ara;

extern "C" {

uint16_t ara_crc16(const uint8_t* d, size_t n) { return crc16(d, n); }
size_t ara_cobs_encode(const uint8_t* in, size_t n, uint8_t* out) { return cobs_encode(in, n, out); }
int ara_cobs_decode(const uint8_t* in, size_t n, uint8_t* out) { return cobs_decode(in, n, out); }
size_t ara_encode_frame(uint8_t type, uint8_t seq, const uint8_t* body, size_t n, uint8_t* out) {
  return encode_frame(type, seq, body, n, out);
}

struct Decoder {
  BodyLength table[8];
  FrameDecoder dec;
  Decoder(const uint8_t* types, const uint8_t* lengths, size_t n) : dec(table, n) {
    for (size_t i = 0; i < n && i < 8; ++i) table[i] = BodyLength{types[i], lengths[i]};
  }
};

void* ara_decoder_new(const uint8_t* types, const uint8_t* lengths, size_t n) {
  return new Decoder(types, lengths, n < 8 ? n : 8);
}
void ara_decoder_free(void* d) { delete static_cast<Decoder*>(d); }
uint32_t ara_decoder_rejected(void* d, int why) { return static_cast<Decoder*>(d)->dec.rejected((Reject)why); }

// Feed n bytes; accepted frames are written to out as [raw_len, raw...] records (raw = the
// decoded frame with its CRC). Returns the number of frames accepted, or -1 if out is too small.
int ara_decoder_feed(void* d, const uint8_t* data, size_t n, uint8_t* out, size_t cap, size_t* used) {
  FrameDecoder& dec = static_cast<Decoder*>(d)->dec;
  Frame f;
  int count = 0;
  size_t o = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!dec.push(data[i], &f)) continue;
    if (o + 1 + f.raw_len > cap) return -1;
    out[o++] = f.raw_len;
    memcpy(out + o, f.raw, f.raw_len);
    o += f.raw_len;
    ++count;
  }
  *used = o;
  return count;
}

int ara_parse_command(const uint8_t* body, size_t n, float* speeds, uint8_t* modes) {
  Command c;
  if (!parse_command(body, n, &c)) return 0;
  memcpy(speeds, c.wheel_speed, sizeof(c.wheel_speed));
  memcpy(modes, c.mode, 2);
  return 1;
}

// values: time_us, ack_seq, 4 angles, 4 speeds, 2 gaps, 2 forces, 2 modes, faults, 8 quat,
// 6 gyro, 6 accel (37 doubles); returns the frame length written to out.
size_t ara_telemetry_frame(uint8_t seq, const double* v, uint8_t* out) {
  Telemetry t;
  t.time_us = (uint32_t)v[0];
  t.ack_seq = (uint8_t)v[1];
  for (int i = 0; i < 4; ++i) t.wheel_angle[i] = (float)v[2 + i];
  for (int i = 0; i < 4; ++i) t.wheel_speed[i] = (float)v[6 + i];
  for (int i = 0; i < 2; ++i) t.gap[i] = (float)v[10 + i];
  for (int i = 0; i < 2; ++i) t.force[i] = (float)v[12 + i];
  t.mode[0] = (uint8_t)v[14];
  t.mode[1] = (uint8_t)v[15];
  t.faults = (uint8_t)v[16];
  for (int i = 0; i < 8; ++i) t.quat[i] = (float)v[17 + i];
  for (int i = 0; i < 6; ++i) t.gyro[i] = (float)v[25 + i];
  for (int i = 0; i < 6; ++i) t.accel[i] = (float)v[31 + i];
  uint8_t body[kTelemetryBody];
  size_t n = pack_telemetry(t, body);
  return encode_frame(kTelemetry, seq, body, n, out);
}

void* ara_watchdog_new(uint32_t timeout_ms) { return new Watchdog(timeout_ms); }
void ara_watchdog_free(void* w) { delete static_cast<Watchdog*>(w); }
void ara_watchdog_kick(void* w, uint32_t now_ms) { static_cast<Watchdog*>(w)->kick(now_ms); }
int ara_watchdog_expired(void* w, uint32_t now_ms) { return static_cast<Watchdog*>(w)->expired(now_ms); }

void* ara_hostlink_new(uint32_t watchdog_ms) { return new HostLink(watchdog_ms); }
void ara_hostlink_free(void* h) { delete static_cast<HostLink*>(h); }
// Push n bytes received at now_ms; returns how many COMMANDs were applied.
int ara_hostlink_push(void* h, const uint8_t* bytes, size_t n, uint32_t now_ms) {
  int applied = 0;
  for (size_t i = 0; i < n; ++i) applied += static_cast<HostLink*>(h)->push(bytes[i], now_ms);
  return applied;
}
int ara_hostlink_poll(void* h, uint32_t now_ms) { return static_cast<HostLink*>(h)->poll(now_ms); }
void ara_hostlink_state(void* h, float* wheels, uint8_t* modes, uint8_t* ack, uint8_t* faults) {
  HostLink* link = static_cast<HostLink*>(h);
  for (int i = 0; i < 4; ++i) wheels[i] = link->command().wheel_speed[i];
  modes[0] = link->command().mode[0];
  modes[1] = link->command().mode[1];
  *ack = link->ack_seq();
  *faults = link->take_faults();
}

}  // extern "C"
