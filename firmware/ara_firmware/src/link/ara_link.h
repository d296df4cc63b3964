// ARA host link, firmware side: CRC-16/CCITT-FALSE, COBS framing, frame decoder, messages and
// the link watchdog (docs/protocol.md). Plain C++ (no Arduino headers): compiled into the
// sketch for the board and with g++ on the host by the test suite.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace ara {

const uint16_t kCrcPoly = 0x1021;  // CRC-16/CCITT-FALSE: init 0xFFFF, no reflection, xorout 0
const uint16_t kCrcInit = 0xFFFF;
const size_t kMaxFrame = 254;  // decoded frame: type + seq + body + crc [bytes]
const size_t kMaxEncoded = kMaxFrame + kMaxFrame / 254 + 1;

enum MsgType : uint8_t { kCommand = 0x01, kHeartbeat = 0x02, kTelemetry = 0x81 };
enum MagnetMode : uint8_t { kTouched = 0, kUntouched = 1, kReleased = 2 };
enum Fault : uint8_t { kFaultWatchdog = 0x01, kFaultGapSensor = 0x02, kFaultBadFrame = 0x04 };
enum Reject { kRejectCobs = 0, kRejectLength, kRejectCrc, kRejectType, kRejectSequence,
              kRejectOverflow, kRejectCount };

const size_t kCommandBody = 19;
const size_t kHeartbeatBody = 4;
const size_t kTelemetryBody = 136;
const float kMaxWheelSpeed = 12.0f;  // [rad/s]

uint16_t crc16(const uint8_t* data, size_t n);
// COBS-encode n bytes into out (room for n + n / 254 + 1); returns the encoded length.
size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out);
// Decode into out (room for n); returns the decoded length, or -1 if the block is invalid.
int cobs_decode(const uint8_t* in, size_t n, uint8_t* out);
// A whole wire frame (COBS + trailing zero) into out (room for kMaxEncoded + 1); returns its
// length, or 0 if the body is too long.
size_t encode_frame(uint8_t type, uint8_t seq, const uint8_t* body, size_t n, uint8_t* out);

struct Frame {
  uint8_t type;
  uint8_t seq;
  uint8_t body_len;
  uint8_t body[kMaxFrame];
  uint8_t raw[kMaxFrame];  // the decoded frame as received, CRC included
  uint8_t raw_len;
};

// Streaming decoder: push() one byte at a time; returns true when a valid frame is complete.
struct BodyLength {
  uint8_t type;
  uint8_t length;
};

class FrameDecoder {
 public:
  FrameDecoder(const BodyLength* table, size_t n);
  bool push(uint8_t byte, Frame* frame);
  void resync();
  uint32_t rejected(Reject why) const { return rejected_[why]; }
  uint32_t bad_frames() const;
  uint32_t accepted() const { return accepted_; }

 private:
  bool finish(Frame* frame);
  const BodyLength* table_;
  size_t table_n_;
  uint8_t buf_[kMaxEncoded + 1];
  size_t len_;
  bool overflow_;
  int16_t last_seq_[256];
  uint32_t rejected_[kRejectCount];
  uint32_t accepted_;
};

struct Command {
  float wheel_speed[4];  // [rad/s] FL, FR, RL, RR
  uint8_t mode[2];       // MagnetMode, front then rear
};

// Parse a COMMAND body; false (nothing changed) if a field is out of range or the command
// would release both arrays (the board's own interlock: one foot always holds).
bool parse_command(const uint8_t* body, size_t n, Command* out);

struct Telemetry {
  uint32_t time_us;
  uint8_t ack_seq;
  float wheel_angle[4], wheel_speed[4], gap[2], force[2];
  uint8_t mode[2];
  uint8_t faults;
  float quat[8], gyro[6], accel[6];
};

// Pack a TELEMETRY body (kTelemetryBody bytes, little-endian) into out.
size_t pack_telemetry(const Telemetry& t, uint8_t* out);

// Heartbeat watchdog on a wrapping millisecond clock (Arduino millis()).
class Watchdog {
 public:
  explicit Watchdog(uint32_t timeout_ms) : timeout_ms_(timeout_ms), last_ms_(0), armed_(false) {}
  void kick(uint32_t now_ms) { last_ms_ = now_ms; armed_ = true; }
  // True once more than timeout_ms have passed since the last kick (or before the first one).
  bool expired(uint32_t now_ms) const { return !armed_ || (uint32_t)(now_ms - last_ms_) > timeout_ms_; }
  uint32_t since(uint32_t now_ms) const { return (uint32_t)(now_ms - last_ms_); }

 private:
  uint32_t timeout_ms_;
  uint32_t last_ms_;
  bool armed_;
};

// What the board does with the host's bytes, the protocol's rules in one place (host-tested):
// - a valid COMMAND (CRC, length, sequence and every field in range) is applied, kicks the
//   watchdog and is acknowledged; a valid HEARTBEAT kicks and is acknowledged, nothing more;
// - a rejected frame (decoder or field check) is never acted on, kicks nothing and raises
//   kFaultBadFrame;
// - `poll()` trips the watchdog when no valid frame arrived for its timeout (and at start-up):
//   the wheel targets go to zero and stay there until the next valid COMMAND (a HEARTBEAT does
//   not restart the wheels); the arrays keep their modes; the host's sequence numbers are
//   forgotten (it may have restarted).
class HostLink {
 public:
  explicit HostLink(uint32_t watchdog_ms);
  // One received byte at time now_ms; true when it completed a COMMAND that was applied.
  bool push(uint8_t byte, uint32_t now_ms);
  // Call every loop before using command(); returns whether the wheels are braked.
  bool poll(uint32_t now_ms);
  bool tripped() const { return tripped_; }
  const Command& command() const { return command_; }
  uint8_t ack_seq() const { return ack_seq_; }
  // The fault bits raised since the last call (kFaultBadFrame), then cleared.
  uint8_t take_faults();
  const FrameDecoder& decoder() const { return decoder_; }

 private:
  BodyLength types_[2];
  FrameDecoder decoder_;
  Watchdog watchdog_;
  Frame rx_;
  Command command_;
  bool tripped_;
  uint8_t ack_seq_;
  uint8_t faults_;
  uint32_t bad_seen_;
};

}  // namespace ara
