// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
#include "firmware.hpp"

#include <cmath>

namespace qf {
namespace fw {
namespace {

// Whether `now` has reached `deadline` on a wrapping µs clock.
bool due(uint32_t now, uint32_t deadline) {
  return static_cast<int32_t>(now - deadline) >= 0;
}

}  // namespace

ThrustCurve default_thrust_curve() {
  ThrustCurve c{};
  constexpr float kMaxN = 8.0f;  // vehicle.motor_thrust_max_n
  for (int i = 0; i < ThrustCurve::kPoints; ++i) {
    const float x = static_cast<float>(i) / (ThrustCurve::kPoints - 1);
    c.thrust_n[i] = kMaxN * x * x;
    c.pulse_us[i] = static_cast<uint16_t>(kEscStopUs + (kEscMaxUs - kEscStopUs) * i /
                                          (ThrustCurve::kPoints - 1));
  }
  return c;
}

uint16_t ThrustCurve::pulse_for(float thrust) const {
  if (!(thrust > thrust_n[0])) return pulse_us[0];  // also NaN: a NaN never reaches a motor
  if (thrust >= thrust_n[kPoints - 1]) return pulse_us[kPoints - 1];
  for (int i = 1; i < kPoints; ++i) {
    if (thrust <= thrust_n[i]) {
      const float f = (thrust - thrust_n[i - 1]) / (thrust_n[i] - thrust_n[i - 1]);
      const float us = pulse_us[i - 1] + f * (pulse_us[i] - pulse_us[i - 1]);
      return static_cast<uint16_t>(std::lround(us));
    }
  }
  return pulse_us[kPoints - 1];
}

float ThrustCurve::thrust_for(uint16_t pulse) const {
  if (pulse <= pulse_us[0]) return thrust_n[0];
  if (pulse >= pulse_us[kPoints - 1]) return thrust_n[kPoints - 1];
  for (int i = 1; i < kPoints; ++i) {
    if (pulse <= pulse_us[i]) {
      const float f = static_cast<float>(pulse - pulse_us[i - 1]) /
                      static_cast<float>(pulse_us[i] - pulse_us[i - 1]);
      return thrust_n[i - 1] + f * (thrust_n[i] - thrust_n[i - 1]);
    }
  }
  return thrust_n[kPoints - 1];
}

Firmware::Firmware(Hardware& hw, const Config& config) : hw_(hw), config_(config) {}

void Firmware::begin() {
  const uint32_t now = hw_.micros();
  hw_.write_esc(esc_us_);
  set_flag(proto::kEscNotReady, !hw_.esc_ready());
  send_hello();
  next_heartbeat_ = now;
  next_arming_ = now;
  next_fault_ = now;
}

void Firmware::send(proto::Frame& frame) {
  uint8_t wire[proto::kMaxWireFrame];
  frame.seq = tx_seq_++;
  const size_t n = proto::encode_frame(frame, wire, sizeof(wire));
  if (n > 0) {
    hw_.serial_write(wire, n);
    ++counters_.frames_sent;
  }
}

void Firmware::send_hello() {
  proto::Frame f;
  f.type = proto::MsgType::kHello;
  f.hello.firmware_major = kVersionMajor;
  f.hello.firmware_minor = kVersionMinor;
  f.hello.firmware_patch = kVersionPatch;
  f.hello.firmware_id = config_.firmware_id;
  send(f);
  next_hello_ = hw_.micros() + config_.hello_period_us;
}

void Firmware::send_arming() {
  proto::Frame f;
  f.type = proto::MsgType::kArmingState;
  f.arming.stamp_us = hw_.micros();
  f.arming.state = armed_ ? proto::kArmed : proto::kDisarmed;
  f.arming.reason = arm_reason_;
  send(f);
  next_arming_ = f.arming.stamp_us + config_.arming_period_us;
}

void Firmware::send_fault() {
  proto::Frame f;
  f.type = proto::MsgType::kFault;
  f.fault.stamp_us = hw_.micros();
  f.fault.flags = flags_;
  const proto::DecoderStats& s = decoder_.stats();
  const uint32_t bad = s.cobs_errors + s.short_frames + s.unknown_types + s.length_errors +
                       s.bad_fields + s.overlong_frames;
  f.fault.rx_crc_errors = static_cast<uint16_t>(s.crc_errors > 0xFFFF ? 0xFFFF : s.crc_errors);
  f.fault.rx_bad_frames = static_cast<uint16_t>(bad > 0xFFFF ? 0xFFFF : bad);
  send(f);
  sent_flags_ = flags_;
  next_fault_ = f.fault.stamp_us + config_.fault_period_us;
}

void Firmware::set_flag(uint32_t flag, bool on) {
  flags_ = on ? (flags_ | flag) : (flags_ & ~flag);
}

void Firmware::set_armed(bool armed, uint8_t reason, uint32_t now) {
  if (armed == armed_) return;
  armed_ = armed;
  arm_reason_ = reason;
  (void)now;
  send_arming();
}

void Firmware::on_command(const proto::MotorCommand& cmd, uint32_t now) {
  if (!version_ok_) {
    ++counters_.commands_ignored;  // a host of another protocol version: never thrust
    return;
  }
  ++counters_.commands_valid;
  have_command_ = true;
  last_command_us_ = now;
  set_flag(proto::kFaultCommandTimeout, false);
  bool clamped = false;
  for (int i = 0; i < 4; ++i) {
    float t = static_cast<float>(proto::mn_si(cmd.thrust_mn[i]));
    if (t > config_.curve.max_thrust_n()) {
      t = config_.curve.max_thrust_n();
      clamped = true;
    }
    thrust_n_[i] = t;
  }
  if (clamped) ++counters_.commands_clamped;
  set_flag(proto::kCommandRejected, clamped);
  set_armed(cmd.armed == 1, proto::kHostRequest, now);
}

void Firmware::on_frame(const proto::Frame& frame, uint32_t now) {
  const bool hello = frame.type == proto::MsgType::kHello;
  const auto event = rx_seq_.observe(frame.seq, hello);
  (void)event;
  switch (frame.type) {
    case proto::MsgType::kHello:
      ++counters_.host_hellos;
      version_ok_ = frame.hello.protocol_version == proto::kProtocolVersion;
      set_flag(proto::kHostVersionMismatch, !version_ok_);
      if (!version_ok_) set_armed(false, proto::kFaultReason, now);
      host_seen_ = version_ok_;
      send_hello();  // every host HELLO is answered (the host does not answer this one)
      break;
    case proto::MsgType::kMotorCommand:
      on_command(frame.motor, now);
      break;
    default:
      break;  // heartbeats only say the host is alive: they do not feed the watchdog
  }
}

void Firmware::apply_outputs(uint32_t now) {
  // The watchdog: no valid command for the timeout -> stop and disarm until a fresh
  // command with armed = 1.
  if (have_command_ && static_cast<uint32_t>(now - last_command_us_) > config_.command_timeout_us) {
    have_command_ = false;
    ++counters_.watchdog_trips;
    set_flag(proto::kFaultCommandTimeout, true);
    set_armed(false, proto::kCommandTimeout, now);
  }
  uint16_t out[4];
  const bool run = armed_ && have_command_ && version_ok_;
  for (int i = 0; i < 4; ++i) {
    out[i] = run ? config_.curve.pulse_for(thrust_n_[i]) : kEscStopUs;
  }
  bool changed = false;
  for (int i = 0; i < 4; ++i) changed = changed || out[i] != esc_us_[i];
  if (changed) {
    for (int i = 0; i < 4; ++i) esc_us_[i] = out[i];
    hw_.write_esc(esc_us_);
  }
}

void Firmware::loop() {
  uint32_t now = hw_.micros();
  uint8_t buf[64];
  size_t n;
  while ((n = hw_.serial_read(buf, sizeof(buf))) > 0) {
    for (size_t i = 0; i < n; ++i) {
      proto::Frame frame;
      proto::DecodeError error;
      size_t nbytes;
      if (decoder_.push(buf[i], &frame, &error, &nbytes) == proto::FrameDecoder::Result::kFrame) {
        on_frame(frame, now);
      }
    }
  }
  now = hw_.micros();
  apply_outputs(now);

  ImuReading imu;
  bool ok = true;
  if (hw_.read_imu(&imu, &ok)) {
    set_flag(proto::kImuNotResponding, !ok);
    if (ok) {
      proto::Frame f;
      f.type = proto::MsgType::kImu;
      f.imu.stamp_us = hw_.micros();
      for (int i = 0; i < 4; ++i) f.imu.quat_wxyz[i] = imu.quat_wxyz[i];
      for (int i = 0; i < 3; ++i) f.imu.gyro[i] = imu.gyro[i];
      for (int i = 0; i < 3; ++i) f.imu.accel[i] = imu.accel[i];
      f.imu.calibration = imu.calibration;
      send(f);
      ++counters_.imu_samples;
    }
  }
  RangeReading front, left;
  if (hw_.read_ranges(&front, &left)) {
    set_flag(proto::kTofFrontFail, !front.responding || front.status == proto::kHardwareFail);
    set_flag(proto::kTofLeftFail, !left.responding || left.status == proto::kHardwareFail);
    proto::Frame f;
    f.type = proto::MsgType::kLidar;
    f.lidar.stamp_us = hw_.micros();
    f.lidar.front_mm = front.mm;
    f.lidar.front_status = front.responding ? front.status : static_cast<uint8_t>(proto::kHardwareFail);
    f.lidar.left_mm = left.mm;
    f.lidar.left_status = left.responding ? left.status : static_cast<uint8_t>(proto::kHardwareFail);
    send(f);
    ++counters_.lidar_samples;
  }
  set_flag(proto::kEscNotReady, !hw_.esc_ready());

  now = hw_.micros();
  if (!host_seen_ && due(now, next_hello_)) send_hello();
  if (due(now, next_heartbeat_)) {
    proto::Frame f;
    f.type = proto::MsgType::kHeartbeat;
    f.heartbeat.stamp_us = now;
    send(f);
    next_heartbeat_ = now + config_.heartbeat_period_us;
  }
  if (due(now, next_arming_)) send_arming();
  if (flags_ != sent_flags_ || due(now, next_fault_)) send_fault();
}

}  // namespace fw
}  // namespace qf
