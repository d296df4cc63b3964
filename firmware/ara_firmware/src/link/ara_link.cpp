// Implementation of ara_link.h; see docs/protocol.md for the wire format.
#include "ara_link.h"

#include <string.h>

namespace ara {

uint16_t crc16(const uint8_t* data, size_t n) {
  uint16_t crc = kCrcInit;
  for (size_t i = 0; i < n; ++i) {
    crc ^= (uint16_t)data[i] << 8;
    for (int b = 0; b < 8; ++b) crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ kCrcPoly) : (uint16_t)(crc << 1);
  }
  return crc;
}

size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out) {
  size_t code_at = 0, o = 1;
  uint8_t code = 1;
  bool full = false;
  for (size_t i = 0; i < n; ++i) {
    full = false;
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        code_at = o++;
        code = 1;
        full = true;
      }
    }
  }
  if (full) return o - 1;  // ends on a full block: no empty trailer (as the reference codec)
  out[code_at] = code;
  return o;
}

int cobs_decode(const uint8_t* in, size_t n, uint8_t* out) {
  size_t i = 0, o = 0;
  while (i < n) {
    uint8_t code = in[i];
    if (code == 0 || i + code > n) return -1;
    for (size_t k = 1; k < code; ++k) {
      if (in[i + k] == 0) return -1;
      out[o++] = in[i + k];
    }
    i += code;
    if (code != 0xFF && i < n) out[o++] = 0;
  }
  return (int)o;
}

size_t encode_frame(uint8_t type, uint8_t seq, const uint8_t* body, size_t n, uint8_t* out) {
  if (n + 4 > kMaxFrame) return 0;
  uint8_t raw[kMaxFrame];
  raw[0] = type;
  raw[1] = seq;
  memcpy(raw + 2, body, n);
  uint16_t crc = crc16(raw, n + 2);
  raw[n + 2] = (uint8_t)(crc >> 8);
  raw[n + 3] = (uint8_t)(crc & 0xFF);
  size_t len = cobs_encode(raw, n + 4, out);
  out[len] = 0;
  return len + 1;
}

FrameDecoder::FrameDecoder(const BodyLength* table, size_t n) : table_(table), table_n_(n) {
  memset(rejected_, 0, sizeof(rejected_));
  accepted_ = 0;
  resync();
}

void FrameDecoder::resync() {
  len_ = 0;
  overflow_ = false;
  for (int i = 0; i < 256; ++i) last_seq_[i] = -1;
}

uint32_t FrameDecoder::bad_frames() const {
  uint32_t sum = 0;
  for (int i = 0; i < kRejectCount; ++i) sum += rejected_[i];
  return sum;
}

bool FrameDecoder::push(uint8_t byte, Frame* frame) {
  if (byte != 0) {
    if (len_ < kMaxEncoded) {
      buf_[len_++] = byte;
    } else if (!overflow_) {
      overflow_ = true;
      ++rejected_[kRejectOverflow];
    }
    return false;
  }
  bool ok = false;
  if (overflow_) {
    overflow_ = false;
  } else if (len_ > 0) {
    ok = finish(frame);
  }
  len_ = 0;
  return ok;
}

bool FrameDecoder::finish(Frame* frame) {
  uint8_t raw[kMaxEncoded];
  int n = cobs_decode(buf_, len_, raw);
  if (n < 0) { ++rejected_[kRejectCobs]; return false; }
  if (n < 4 || n > (int)kMaxFrame) { ++rejected_[kRejectLength]; return false; }
  uint16_t crc = (uint16_t)((raw[n - 2] << 8) | raw[n - 1]);
  if (crc16(raw, n - 2) != crc) { ++rejected_[kRejectCrc]; return false; }
  uint8_t type = raw[0], seq = raw[1];
  size_t body = (size_t)n - 4;
  int expected = -1;
  for (size_t i = 0; i < table_n_; ++i)
    if (table_[i].type == type) expected = table_[i].length;
  if (expected < 0) { ++rejected_[kRejectType]; return false; }
  if ((int)body != expected) { ++rejected_[kRejectLength]; return false; }
  if (last_seq_[type] >= 0) {
    uint8_t ahead = (uint8_t)(seq - (uint8_t)last_seq_[type]);
    if (ahead == 0 || ahead >= 128) { ++rejected_[kRejectSequence]; return false; }
  }
  last_seq_[type] = seq;
  ++accepted_;
  frame->type = type;
  frame->seq = seq;
  frame->body_len = (uint8_t)body;
  memcpy(frame->body, raw + 2, body);
  memcpy(frame->raw, raw, (size_t)n);
  frame->raw_len = (uint8_t)n;
  return true;
}

static float get_f32(const uint8_t* p) {
  uint32_t u = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
  float f;
  memcpy(&f, &u, 4);
  return f;
}

static uint8_t* put_f32(uint8_t* p, float f) {
  uint32_t u;
  memcpy(&u, &f, 4);
  for (int i = 0; i < 4; ++i) *p++ = (uint8_t)(u >> (8 * i));
  return p;
}

bool parse_command(const uint8_t* body, size_t n, Command* out) {
  if (n != kCommandBody) return false;
  Command c;
  for (int i = 0; i < 4; ++i) {
    c.wheel_speed[i] = get_f32(body + 4 * i);
    float w = c.wheel_speed[i];
    if (!(w >= -kMaxWheelSpeed && w <= kMaxWheelSpeed)) return false;  // also rejects NaN
  }
  for (int k = 0; k < 2; ++k) {
    c.mode[k] = body[16 + k];
    if (c.mode[k] > kReleased) return false;
  }
  if (c.mode[0] == kReleased && c.mode[1] == kReleased) return false;
  *out = c;
  return true;
}

HostLink::HostLink(uint32_t watchdog_ms)
    : types_{{kCommand, kCommandBody}, {kHeartbeat, kHeartbeatBody}},
      decoder_(types_, 2),
      watchdog_(watchdog_ms),
      tripped_(true),
      ack_seq_(0),
      faults_(0),
      bad_seen_(0) {
  for (int i = 0; i < 4; ++i) command_.wheel_speed[i] = 0.0f;
  command_.mode[0] = command_.mode[1] = kUntouched;
}

bool HostLink::push(uint8_t byte, uint32_t now_ms) {
  bool got = decoder_.push(byte, &rx_);
  if (decoder_.bad_frames() != bad_seen_) {
    bad_seen_ = decoder_.bad_frames();
    faults_ |= kFaultBadFrame;
  }
  if (!got) return false;
  if (rx_.type == kCommand) {
    Command c;
    if (!parse_command(rx_.body, rx_.body_len, &c)) {
      faults_ |= kFaultBadFrame;
      return false;
    }
    command_ = c;
    tripped_ = false;
  }
  watchdog_.kick(now_ms);
  ack_seq_ = rx_.seq;
  return rx_.type == kCommand;
}

bool HostLink::poll(uint32_t now_ms) {
  if (!tripped_ && watchdog_.expired(now_ms)) {
    tripped_ = true;
    for (int i = 0; i < 4; ++i) command_.wheel_speed[i] = 0.0f;
    decoder_.resync();
  }
  return tripped_;
}

uint8_t HostLink::take_faults() {
  uint8_t f = faults_;
  faults_ = 0;
  return f;
}

size_t pack_telemetry(const Telemetry& t, uint8_t* out) {
  uint8_t* p = out;
  for (int i = 0; i < 4; ++i) *p++ = (uint8_t)(t.time_us >> (8 * i));
  *p++ = t.ack_seq;
  for (int i = 0; i < 4; ++i) p = put_f32(p, t.wheel_angle[i]);
  for (int i = 0; i < 4; ++i) p = put_f32(p, t.wheel_speed[i]);
  for (int i = 0; i < 2; ++i) p = put_f32(p, t.gap[i]);
  for (int i = 0; i < 2; ++i) p = put_f32(p, t.force[i]);
  *p++ = t.mode[0];
  *p++ = t.mode[1];
  *p++ = t.faults;
  for (int i = 0; i < 8; ++i) p = put_f32(p, t.quat[i]);
  for (int i = 0; i < 6; ++i) p = put_f32(p, t.gyro[i]);
  for (int i = 0; i < 6; ++i) p = put_f32(p, t.accel[i]);
  return (size_t)(p - out);
}

}  // namespace ara
