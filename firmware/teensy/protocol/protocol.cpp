// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
#include "protocol.hpp"

#include <cmath>
#include <cstring>

namespace qf {
namespace proto {
namespace {

void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v & 0xFF);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void put_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFF);
}
uint16_t get_u16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }
uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
void put_i16(uint8_t* p, int16_t v) { put_u16(p, static_cast<uint16_t>(v)); }
int16_t get_i16(const uint8_t* p) { return static_cast<int16_t>(get_u16(p)); }
void put_ack(uint8_t* p, const Ack& a) {
  p[0] = a.flags; put_u16(p + 1, a.arming_seq); put_u16(p + 3, a.fault_seq);
}
Ack get_ack(const uint8_t* p) {
  Ack a;
  a.flags = p[0]; a.arming_seq = get_u16(p + 1); a.fault_seq = get_u16(p + 3);
  return a;
}

// Payload of `f` into p (p has kMaxPayload bytes); returns its size.
size_t encode_payload(const Frame& f, uint8_t* p) {
  switch (f.type) {
    case MsgType::kHello:
      p[0] = f.hello.protocol_version; p[1] = f.hello.firmware_major;
      p[2] = f.hello.firmware_minor; p[3] = f.hello.firmware_patch;
      put_u32(p + 4, f.hello.firmware_id);
      p[8] = f.hello.reset_cause;
      put_ack(p + 9, f.hello.ack);
      return 14;
    case MsgType::kHeartbeat:
      put_u32(p, f.heartbeat.stamp_us);
      put_ack(p + 4, f.heartbeat.ack);
      return 9;
    case MsgType::kImu:
      put_u32(p, f.imu.stamp_us);
      for (int i = 0; i < 4; ++i) put_i16(p + 4 + 2 * i, f.imu.quat_wxyz[i]);
      for (int i = 0; i < 3; ++i) put_i16(p + 12 + 2 * i, f.imu.gyro[i]);
      for (int i = 0; i < 3; ++i) put_i16(p + 18 + 2 * i, f.imu.accel[i]);
      p[24] = f.imu.calibration;
      return 25;
    case MsgType::kLidar:
      put_u32(p, f.lidar.stamp_us);
      put_u16(p + 4, f.lidar.front_mm); p[6] = f.lidar.front_status;
      put_u16(p + 7, f.lidar.left_mm); p[9] = f.lidar.left_status;
      return 10;
    case MsgType::kArmingState:
      put_u32(p, f.arming.stamp_us); p[4] = f.arming.state; p[5] = f.arming.reason;
      return 6;
    case MsgType::kFault:
      put_u32(p, f.fault.stamp_us); put_u32(p + 4, f.fault.flags);
      put_u16(p + 8, f.fault.rx_crc_errors); put_u16(p + 10, f.fault.rx_bad_frames);
      put_u16(p + 12, f.fault.tx_dropped);
      return 14;
    case MsgType::kBattery:
      put_u32(p, f.battery.stamp_us); put_u16(p + 4, f.battery.voltage_mv);
      p[6] = f.battery.flags;
      return 7;
    case MsgType::kMotorCommand:
      put_u32(p, f.motor.sample_stamp_us);
      for (int i = 0; i < 4; ++i) put_u16(p + 4 + 2 * i, f.motor.thrust_mn[i]);
      p[12] = f.motor.armed;
      return 13;
    // ---- H2 ----
    case MsgType::kSensorStatus: {
      const SensorStatus& s = f.sensor_status;
      put_u32(p, s.stamp_us);
      for (int i = 0; i < kSensorCount; ++i) {
        uint8_t* q = p + 4 + 6 * i;
        q[0] = s.sensor[i].state; q[1] = s.sensor[i].cause;
        put_u16(q + 2, s.sensor[i].errors); put_u16(q + 4, s.sensor[i].starts);
      }
      put_u16(p + 22, s.i2c_khz); put_u16(p + 24, s.loop_max_us);
      put_u16(p + 26, s.loop_overruns); p[28] = s.fusion; p[29] = s.calibration;
      return 30;
    }
    case MsgType::kBringupStatus:
      put_u32(p, f.bringup.stamp_us); p[4] = f.bringup.mode; p[5] = f.bringup.motor;
      put_u16(p + 6, f.bringup.pulse_us); put_u16(p + 8, f.bringup.remaining_ms);
      p[10] = f.bringup.result;
      return 11;
    case MsgType::kThrustCurve:
      put_u32(p, f.curve.curve_id);
      for (int i = 0; i < kCurvePoints; ++i) put_u16(p + 4 + 2 * i, f.curve.thrust_mn[i]);
      for (int i = 0; i < kCurvePoints; ++i) put_u16(p + 26 + 2 * i, f.curve.pulse_us[i]);
      return 48;
    case MsgType::kSensorConfig:
      p[0] = f.sensor_config.fusion;
      return 1;
    case MsgType::kMotorTest:
      p[0] = f.motor_test.motor; p[1] = f.motor_test.by_thrust;
      put_u16(p + 2, f.motor_test.value); put_u16(p + 4, f.motor_test.duration_ms);
      put_u16(p + 6, f.motor_test.limit_mn); put_u32(p + 8, f.motor_test.confirm);
      return 12;
    case MsgType::kEscCalibration:
      p[0] = f.esc_cal.stage; put_u32(p + 1, f.esc_cal.confirm);
      return 5;
    // ---- end H2 ----
  }
  return 0;
}

}  // namespace

int payload_size(uint8_t type) {
  switch (static_cast<MsgType>(type)) {
    case MsgType::kHello: return 14;
    case MsgType::kHeartbeat: return 9;
    case MsgType::kImu: return 25;
    case MsgType::kLidar: return 10;
    case MsgType::kArmingState: return 6;
    case MsgType::kFault: return 14;
    case MsgType::kBattery: return 7;
    case MsgType::kMotorCommand: return 13;
    // ---- H2 ----
    case MsgType::kSensorStatus: return 30;
    case MsgType::kBringupStatus: return 11;
    case MsgType::kThrustCurve: return 48;
    case MsgType::kSensorConfig: return 1;
    case MsgType::kMotorTest: return 12;
    case MsgType::kEscCalibration: return 5;
    // ---- end H2 ----
  }
  return -1;
}

uint16_t crc16_ccitt_false(const uint8_t* data, size_t len) {
  uint16_t crc = 0xFFFF;
  for (size_t i = 0; i < len; ++i) {
    crc ^= static_cast<uint16_t>(data[i]) << 8;
    for (int b = 0; b < 8; ++b) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021)
                           : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

size_t cobs_encode(const uint8_t* in, size_t len, uint8_t* out, size_t cap) {
  if (cap < len + len / 254 + 1) return 0;
  size_t code_at = 0, o = 1;
  uint8_t code = 1;
  bool full = false;   // the last byte completed a 254-byte block (code 0xFF)
  for (size_t i = 0; i < len; ++i) {
    full = false;
    if (in[i] == 0) {
      out[code_at] = code; code_at = o++; code = 1;
    } else {
      out[o++] = in[i];
      if (++code == 0xFF) { out[code_at] = code; code_at = o++; code = 1; full = true; }
    }
  }
  if (full) return o - 1;   // canonical: no empty block after a final 0xFF block
  out[code_at] = code;
  return o;
}

size_t cobs_decode(const uint8_t* in, size_t len, uint8_t* out, size_t cap) {
  size_t i = 0, o = 0;
  while (i < len) {
    uint8_t code = in[i];
    if (code == 0 || i + code > len) return 0;
    for (size_t k = i + 1; k < i + code; ++k) {
      if (in[k] == 0 || o >= cap) return 0;
      out[o++] = in[k];
    }
    i += code;
    if (code != 0xFF && i < len) {
      if (o >= cap) return 0;
      out[o++] = 0;
    }
  }
  return o;
}

int32_t quantise(double value, double lsb, int32_t lo, int32_t hi, bool* ok) {
  if (!std::isfinite(value)) { *ok = false; return 0; }
  const double scaled = value * lsb;
  if (scaled >= hi) return hi;
  if (scaled <= lo) return lo;
  const double magnitude = std::fabs(scaled);
  double whole = std::floor(magnitude);
  if (magnitude - whole >= 0.5) whole += 1.0;   // exact, as the host does
  const int32_t w = static_cast<int32_t>(whole);
  return scaled >= 0 ? w : -w;
}

bool imu_from_si(uint32_t stamp_us, const double quat_wxyz[4], const double gyro_rad_s[3],
                 const double accel_mps2[3], uint8_t calibration, ImuSample* out) {
  bool ok = true;
  ImuSample s;
  s.stamp_us = stamp_us;
  for (int i = 0; i < 4; ++i)
    s.quat_wxyz[i] = static_cast<int16_t>(quantise(quat_wxyz[i], kQuatLsb, -32768, 32767, &ok));
  for (int i = 0; i < 3; ++i)
    s.gyro[i] = static_cast<int16_t>(
        quantise(gyro_rad_s[i] * kRadToDeg, kGyroLsbPerDps, -32768, 32767, &ok));
  for (int i = 0; i < 3; ++i)
    s.accel[i] = static_cast<int16_t>(
        quantise(accel_mps2[i], kAccelLsbPerMps2, -32768, 32767, &ok));
  s.calibration = calibration;
  if (ok) *out = s;
  return ok;
}

bool lidar_from_si(uint32_t stamp_us, double front_m, uint8_t front_status, double left_m,
                   uint8_t left_status, LidarRanges* out) {
  bool ok = true;
  LidarRanges r;
  r.stamp_us = stamp_us;
  r.front_mm = static_cast<uint16_t>(quantise(front_m, kMmPerM, 0, 0xFFFF, &ok));
  r.front_status = front_status;
  r.left_mm = static_cast<uint16_t>(quantise(left_m, kMmPerM, 0, 0xFFFF, &ok));
  r.left_status = left_status;
  if (ok) *out = r;
  return ok;
}

bool motor_from_si(uint32_t sample_stamp_us, const double thrust_n[4], bool armed,
                   MotorCommand* out) {
  bool ok = true;
  MotorCommand m;
  m.sample_stamp_us = sample_stamp_us;
  for (int i = 0; i < 4; ++i)
    m.thrust_mn[i] = static_cast<uint16_t>(quantise(thrust_n[i], kMnPerN, 0, 0xFFFF, &ok));
  m.armed = armed ? 1 : 0;
  if (ok) *out = m;
  return ok;
}

bool battery_from_si(uint32_t stamp_us, double voltage_v, uint8_t flags, Battery* out) {
  bool ok = true;
  Battery b;
  b.stamp_us = stamp_us;
  b.voltage_mv = static_cast<uint16_t>(quantise(voltage_v, kMvPerV, 0, 0xFFFF, &ok));
  b.flags = flags;
  if (ok) *out = b;
  return ok;
}

bool curve_from_si(uint32_t curve_id, const double thrust_n[kCurvePoints],
                   const uint16_t pulse_us[kCurvePoints], ThrustCurveMsg* out) {
  bool ok = true;
  ThrustCurveMsg c;
  c.curve_id = curve_id;
  for (int i = 0; i < kCurvePoints; ++i) {
    c.thrust_mn[i] = static_cast<uint16_t>(quantise(thrust_n[i], kMnPerN, 0, 0xFFFF, &ok));
    c.pulse_us[i] = pulse_us[i];
  }
  if (ok) *out = c;
  return ok;
}

size_t encode_frame(const Frame& frame, uint8_t* out, size_t cap) {
  uint8_t raw[kMaxRawFrame];
  raw[0] = static_cast<uint8_t>(frame.type);
  put_u16(raw + 1, frame.seq);
  const size_t n = kHeaderSize + encode_payload(frame, raw + kHeaderSize);
  put_u16(raw + n, crc16_ccitt_false(raw, n));
  if (cap < 2) return 0;
  out[0] = 0;
  const size_t enc = cobs_encode(raw, n + kCrcSize, out + 1, cap - 2);
  if (enc == 0) return 0;
  out[1 + enc] = 0;
  return enc + 2;
}

const char* decode_error_name(DecodeError e) {
  switch (e) {
    case DecodeError::kNone: return "none";
    case DecodeError::kCobs: return "cobs_errors";
    case DecodeError::kShortFrame: return "short_frames";
    case DecodeError::kCrc: return "crc_errors";
    case DecodeError::kUnknownType: return "unknown_types";
    case DecodeError::kLength: return "length_errors";
    case DecodeError::kBadFields: return "bad_fields";
    case DecodeError::kOverlong: return "overlong_frames";
  }
  return "?";
}

DecodeError decode_raw(const uint8_t* raw, size_t len, Frame* out) {
  if (len < kHeaderSize + kCrcSize) return DecodeError::kShortFrame;
  const size_t body = len - kCrcSize;
  if (crc16_ccitt_false(raw, body) != get_u16(raw + body)) return DecodeError::kCrc;
  const int size = payload_size(raw[0]);
  if (size < 0) return DecodeError::kUnknownType;
  const size_t have = body - kHeaderSize;
  if (have < static_cast<size_t>(size)) return DecodeError::kShortFrame;
  if (have > static_cast<size_t>(size)) return DecodeError::kLength;
  const uint8_t* p = raw + kHeaderSize;
  Frame f;
  f.type = static_cast<MsgType>(raw[0]);
  f.seq = get_u16(raw + 1);
  switch (f.type) {
    case MsgType::kHello:
      f.hello.protocol_version = p[0]; f.hello.firmware_major = p[1];
      f.hello.firmware_minor = p[2]; f.hello.firmware_patch = p[3];
      f.hello.firmware_id = get_u32(p + 4);
      f.hello.reset_cause = p[8];
      f.hello.ack = get_ack(p + 9);
      break;
    case MsgType::kHeartbeat:
      f.heartbeat.stamp_us = get_u32(p);
      f.heartbeat.ack = get_ack(p + 4);
      break;
    case MsgType::kImu:
      f.imu.stamp_us = get_u32(p);
      for (int i = 0; i < 4; ++i) f.imu.quat_wxyz[i] = get_i16(p + 4 + 2 * i);
      for (int i = 0; i < 3; ++i) f.imu.gyro[i] = get_i16(p + 12 + 2 * i);
      for (int i = 0; i < 3; ++i) f.imu.accel[i] = get_i16(p + 18 + 2 * i);
      f.imu.calibration = p[24];
      break;
    case MsgType::kLidar:
      f.lidar.stamp_us = get_u32(p);
      f.lidar.front_mm = get_u16(p + 4); f.lidar.front_status = p[6];
      f.lidar.left_mm = get_u16(p + 7); f.lidar.left_status = p[9];
      break;
    case MsgType::kArmingState:
      f.arming.stamp_us = get_u32(p); f.arming.state = p[4]; f.arming.reason = p[5];
      break;
    case MsgType::kFault:
      f.fault.stamp_us = get_u32(p); f.fault.flags = get_u32(p + 4);
      f.fault.rx_crc_errors = get_u16(p + 8); f.fault.rx_bad_frames = get_u16(p + 10);
      f.fault.tx_dropped = get_u16(p + 12);
      break;
    case MsgType::kBattery:
      f.battery.stamp_us = get_u32(p); f.battery.voltage_mv = get_u16(p + 4);
      f.battery.flags = p[6];
      break;
    case MsgType::kMotorCommand:
      f.motor.sample_stamp_us = get_u32(p);
      for (int i = 0; i < 4; ++i) f.motor.thrust_mn[i] = get_u16(p + 4 + 2 * i);
      f.motor.armed = p[12];
      if (f.motor.armed > 1) return DecodeError::kBadFields;
      break;
    // ---- H2 ----
    case MsgType::kSensorStatus: {
      SensorStatus& s = f.sensor_status;
      s.stamp_us = get_u32(p);
      for (int i = 0; i < kSensorCount; ++i) {
        const uint8_t* q = p + 4 + 6 * i;
        s.sensor[i].state = q[0]; s.sensor[i].cause = q[1];
        s.sensor[i].errors = get_u16(q + 2); s.sensor[i].starts = get_u16(q + 4);
      }
      s.i2c_khz = get_u16(p + 22); s.loop_max_us = get_u16(p + 24);
      s.loop_overruns = get_u16(p + 26); s.fusion = p[28]; s.calibration = p[29];
      break;
    }
    case MsgType::kBringupStatus:
      f.bringup.stamp_us = get_u32(p); f.bringup.mode = p[4]; f.bringup.motor = p[5];
      f.bringup.pulse_us = get_u16(p + 6); f.bringup.remaining_ms = get_u16(p + 8);
      f.bringup.result = p[10];
      break;
    case MsgType::kThrustCurve:
      f.curve.curve_id = get_u32(p);
      for (int i = 0; i < kCurvePoints; ++i) f.curve.thrust_mn[i] = get_u16(p + 4 + 2 * i);
      for (int i = 0; i < kCurvePoints; ++i) f.curve.pulse_us[i] = get_u16(p + 26 + 2 * i);
      break;
    case MsgType::kSensorConfig:
      f.sensor_config.fusion = p[0];
      if (f.sensor_config.fusion > kFusionImuPlus) return DecodeError::kBadFields;
      break;
    case MsgType::kMotorTest:
      f.motor_test.motor = p[0]; f.motor_test.by_thrust = p[1];
      f.motor_test.value = get_u16(p + 2); f.motor_test.duration_ms = get_u16(p + 4);
      f.motor_test.limit_mn = get_u16(p + 6); f.motor_test.confirm = get_u32(p + 8);
      if (f.motor_test.motor > 4 || f.motor_test.by_thrust > 1) return DecodeError::kBadFields;
      break;
    case MsgType::kEscCalibration:
      f.esc_cal.stage = p[0]; f.esc_cal.confirm = get_u32(p + 1);
      if (f.esc_cal.stage > 2) return DecodeError::kBadFields;
      break;
    // ---- end H2 ----
  }
  *out = f;
  return DecodeError::kNone;
}

void FrameDecoder::count(DecodeError e, size_t nbytes) {
  switch (e) {
    case DecodeError::kCobs: ++stats_.cobs_errors; break;
    case DecodeError::kShortFrame: ++stats_.short_frames; break;
    case DecodeError::kCrc: ++stats_.crc_errors; break;
    case DecodeError::kUnknownType: ++stats_.unknown_types; break;
    case DecodeError::kLength: ++stats_.length_errors; break;
    case DecodeError::kBadFields: ++stats_.bad_fields; break;
    case DecodeError::kOverlong: ++stats_.overlong_frames; break;
    case DecodeError::kNone: return;
  }
  ++stats_.resyncs;
  stats_.bytes_discarded += static_cast<uint32_t>(nbytes);
}

FrameDecoder::Result FrameDecoder::push(uint8_t byte, Frame* frame, DecodeError* error,
                                        size_t* nbytes) {
  ++stats_.bytes_in;
  if (byte != 0) {
    if (hunting_) {
      ++hunted_;
    } else if (len_ == kMaxEncodedFrame) {
      hunting_ = true;
      hunted_ = len_ + 1;
      len_ = 0;
    } else {
      buf_[len_++] = byte;
    }
    return Result::kNothing;
  }
  if (hunting_) {
    hunting_ = false;
    *error = DecodeError::kOverlong;
    *nbytes = hunted_;
    count(*error, hunted_);
    hunted_ = 0;
    return Result::kError;
  }
  if (len_ == 0) return Result::kNothing;   // idle delimiter
  const size_t n = len_;
  len_ = 0;
  uint8_t raw[kMaxEncodedFrame];
  const size_t rawlen = cobs_decode(buf_, n, raw, sizeof raw);
  DecodeError e = rawlen == 0 ? DecodeError::kCobs : decode_raw(raw, rawlen, frame);
  if (e == DecodeError::kNone) {
    ++stats_.frames;
    return Result::kFrame;
  }
  *error = e;
  *nbytes = n;
  count(e, n);
  return Result::kError;
}

SequenceTracker::Event SequenceTracker::observe(uint16_t seq, bool is_hello) {
  last_lost_ = 0;
  Event ev;
  if (!started_) {
    ev = Event::kFirst;
    started_ = true;
  } else {
    const uint16_t delta = static_cast<uint16_t>(seq - expected_);
    if (is_hello && !(delta == 0 && seq != 0)) {
      ev = Event::kRestart;
    } else if (delta == 0) {
      ev = Event::kInOrder;
    } else if (delta < 0x8000) {
      ev = Event::kGap;
      ++gaps_;
      lost_ += delta;
      last_lost_ = delta;
    } else {
      ev = Event::kRestart;
    }
  }
  if (ev == Event::kRestart) ++restarts_;
  expected_ = static_cast<uint16_t>(seq + 1);
  return ev;
}

}  // namespace proto
}  // namespace qf
