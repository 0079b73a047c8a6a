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

// Whether `seq` lies in [first, last] on the wrapping 16-bit sequence.
bool seq_in(uint16_t seq, uint16_t first, uint16_t last) {
  return static_cast<uint16_t>(seq - first) <= static_cast<uint16_t>(last - first);
}

}  // namespace

// ---- fail-safe rules (H1) ---------------------------------------------------------------

uint8_t reset_cause_from_rcm(uint8_t srs0, uint8_t srs1, bool fault_marker) {
  // RCM_SRS0: POR 0x80, PIN 0x40, WDOG 0x20, LOL 0x08, LOC 0x04, LVD 0x02;
  // RCM_SRS1: SW 0x04, LOCKUP 0x02 (K66 reference manual, RCM chapter; kinetis.h).
  if (srs0 & 0x80) return proto::kResetPowerOn;     // a power-on also sets LVD
  if (srs0 & 0x02) return proto::kResetLowVoltage;
  if (srs0 & 0x20) return fault_marker ? proto::kResetFault : proto::kResetWatchdog;
  if (srs1 & 0x02) return proto::kResetLockup;
  if (srs1 & 0x04) return fault_marker ? proto::kResetFault : proto::kResetSoftware;
  if (srs0 & 0x0C) return proto::kResetClockLoss;
  if (srs0 & 0x40) return proto::kResetPin;
  return proto::kResetUnknown;
}

bool TxQueue::push(const uint8_t* data, size_t len) {
  if (len > kBytes - size_) return false;
  size_t tail = (head_ + size_) % kBytes;
  for (size_t i = 0; i < len; ++i) {
    buf_[tail] = data[i];
    tail = tail + 1 == kBytes ? 0 : tail + 1;
  }
  size_ += len;
  return true;
}

size_t TxQueue::peek(const uint8_t** data) const {
  *data = buf_ + head_;
  const size_t run = kBytes - head_;
  return size_ < run ? size_ : run;
}

void TxQueue::pop(size_t len) {
  if (len > size_) len = size_;
  head_ = (head_ + len) % kBytes;
  size_ -= len;
}

void EscPower::update(uint16_t mv, uint32_t now, uint16_t on_mv, uint16_t hysteresis_mv,
                      uint32_t arming_us) {
  const uint16_t off_mv = on_mv > hysteresis_mv ? static_cast<uint16_t>(on_mv - hysteresis_mv) : 0;
  if (!present_ && mv >= on_mv) {
    present_ = true;
    since_us_ = now;
  } else if (present_ && mv < off_mv) {
    present_ = false;
    ready_ = false;
  }
  if (present_ && !ready_ && static_cast<uint32_t>(now - since_us_) >= arming_us) ready_ = true;
}

void Firmware::Report::sent(uint16_t seq) {
  if (!have_seq) first_seq = seq;
  have_seq = true;
  last_seq = seq;
}

bool Firmware::Report::ack(uint16_t seq) {
  if (!pending || !have_seq || !seq_in(seq, first_seq, last_seq)) return false;
  pending = false;
  return true;
}

// ---- the thrust curve -------------------------------------------------------------------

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

// ---- H2 ----
bool curve_from_message(const proto::ThrustCurveMsg& m, ThrustCurve* out) {
  if (m.thrust_mn[0] != 0 || m.pulse_us[0] != kEscStopUs) return false;
  for (int i = 1; i < ThrustCurve::kPoints; ++i) {
    if (m.thrust_mn[i] <= m.thrust_mn[i - 1] || m.pulse_us[i] <= m.pulse_us[i - 1]) return false;
  }
  if (m.pulse_us[ThrustCurve::kPoints - 1] > kEscMaxUs) return false;
  for (int i = 0; i < ThrustCurve::kPoints; ++i) {
    out->thrust_n[i] = static_cast<float>(proto::mn_si(m.thrust_mn[i]));
    out->pulse_us[i] = m.pulse_us[i];
  }
  return true;
}
// ---- end H2 ----

Firmware::Firmware(Hardware& hw, const Config& config)
    : hw_(hw), config_(config), sensors_(hw, config.sensors),
      curve_valid_(!config.require_host_curve), bringup_(config.bringup) {}

void Firmware::begin() {
  const uint32_t now = hw_.micros();
  hw_.write_esc(esc_us_);
  set_flag(proto::kEscNotReady, true);   // until the battery says the ESCs have started
  set_flag(proto::kNoHost, true);
  set_flag(proto::kArmLatched, latched_);
  send_hello();
  arming_report_.changed();
  fault_report_.changed();
  next_heartbeat_ = now;
  next_arming_ = now;
  next_fault_ = now;
  next_battery_ = now;
  drain_tx();
  sensors_.begin(now);  // H2: schedules the sensor starts; none runs (or waits) here
  next_sensor_status_ = now;
}

bool Firmware::send(proto::Frame& frame, uint16_t* seq) {
  uint8_t wire[proto::kMaxWireFrame];
  frame.seq = tx_seq_;
  const size_t n = proto::encode_frame(frame, wire, sizeof(wire));
  if (n == 0) return false;
  bool queued;
  if (config_.tx_direct) {
    // Protocol 1's path: into the current USB packet if it fits, else lost (the seq is
    // spent either way, as it was).
    queued = hw_.serial_room() >= n;
    if (queued) hw_.serial_write(wire, n);
    ++tx_seq_;
  } else {
    queued = txq_.push(wire, n);
    if (queued) ++tx_seq_;   // a frame never queued takes no seq: the host sees no gap
  }
  if (queued) {
    ++counters_.frames_sent;
    if (seq != nullptr) *seq = frame.seq;
  } else {
    ++counters_.tx_dropped;
    tx_drop_event_ = true;
  }
  return queued;
}

void Firmware::drain_tx() {
  if (config_.tx_direct) return;   // protocol 1: the core's 5 ms flush timer sends
  bool wrote = false;
  const uint8_t* data;
  size_t run;
  while ((run = txq_.peek(&data)) > 0) {
    const size_t room = hw_.serial_room();
    if (room == 0) break;           // every USB packet is queued for the host: next pass
    const size_t n = run < room ? run : room;
    hw_.serial_write(data, n);
    txq_.pop(n);
    wrote = true;
  }
  // Once per pass, and only after a write: send_now() with no partial packet sends a
  // zero-length one (usb_serial_flush_output), so calling it every pass would flood.
  if (wrote) hw_.serial_send_now();
}

void Firmware::send_hello() {
  proto::Frame f;
  f.type = proto::MsgType::kHello;
  f.hello.firmware_major = kVersionMajor;
  f.hello.firmware_minor = kVersionMinor;
  f.hello.firmware_patch = kVersionPatch;
  f.hello.firmware_id = config_.firmware_id;
  f.hello.reset_cause = hw_.reset_cause();
  send(f);
  next_hello_ = hw_.micros() + config_.hello_period_us;
}

void Firmware::send_arming() {
  proto::Frame f;
  f.type = proto::MsgType::kArmingState;
  f.arming.stamp_us = hw_.micros();
  f.arming.state = armed_ ? proto::kArmed : proto::kDisarmed;
  f.arming.reason = arm_reason_;
  uint16_t seq;
  ++counters_.arming_frames;
  if (send(f, &seq)) arming_report_.sent(seq);
  next_arming_ = f.arming.stamp_us + config_.arming_period_us;
  arming_report_.next_resend = f.arming.stamp_us + config_.resend_period_us;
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
  const uint32_t dropped = counters_.tx_dropped;
  f.fault.tx_dropped = static_cast<uint16_t>(dropped > 0xFFFF ? 0xFFFF : dropped);
  uint16_t seq;
  ++counters_.fault_frames;
  if (send(f, &seq)) fault_report_.sent(seq);
  sent_flags_ = flags_;
  next_fault_ = f.fault.stamp_us + config_.fault_period_us;
  fault_report_.next_resend = f.fault.stamp_us + config_.resend_period_us;
}

void Firmware::send_battery(uint16_t mv, uint32_t now) {
  proto::Frame f;
  f.type = proto::MsgType::kBattery;
  f.battery.stamp_us = now;
  f.battery.voltage_mv = mv;
  f.battery.flags = esc_power_.present() ? proto::kEscPowerPresent : 0;
  send(f);
}

void Firmware::set_flag(uint32_t flag, bool on) {
  flags_ = on ? (flags_ | flag) : (flags_ & ~flag);
}

// A flag raised by an event and held for flag_hold_us after the last one.
void Firmware::hold_flag(uint32_t flag, bool event, bool* held, uint32_t* since, uint32_t now) {
  if (event) {
    *held = true;
    *since = now;
  } else if (*held && static_cast<uint32_t>(now - *since) >= config_.flag_hold_us) {
    *held = false;
  }
  set_flag(flag, *held);
}

void Firmware::set_armed(bool armed, uint8_t reason, uint32_t now) {
  if (armed == armed_) return;
  armed_ = armed;
  arm_reason_ = reason;
  (void)now;
  arming_report_.changed();
  send_arming();
}

// Stop and stay stopped until the host sends armed = 0, then armed = 1 with zero thrust.
void Firmware::disarm_latched(uint8_t reason, uint32_t now) {
  latched_ = true;
  set_flag(proto::kArmLatched, true);
  set_armed(false, reason, now);
}

void Firmware::on_command(const proto::MotorCommand& cmd, uint32_t now) {
  if (!version_ok_ || !host_seen_) {
    ++counters_.commands_ignored;  // no valid HELLO yet, or another version: never thrust
    return;
  }
  ++counters_.commands_valid;
  have_command_ = true;
  last_command_us_ = now;
  set_flag(proto::kFaultCommandTimeout, false);
  bool clamped = false, zero = true;
  for (int i = 0; i < 4; ++i) {
    zero = zero && cmd.thrust_mn[i] == 0;
    float t = static_cast<float>(proto::mn_si(cmd.thrust_mn[i]));
    if (t > config_.curve.max_thrust_n()) {
      t = config_.curve.max_thrust_n();
      clamped = true;
    }
    thrust_n_[i] = t;
  }
  if (clamped) ++counters_.commands_clamped;
  set_flag(proto::kCommandRejected, clamped);
  if (cmd.armed == 0) {
    latched_ = false;                 // the host has seen the stop: it may arm again
    set_flag(proto::kArmLatched, false);
    set_flag(proto::kArmThrustNotZero, false);
    set_armed(false, proto::kHostRequest, now);
    return;
  }
  if (armed_) return;
  bringup_.on_arm_request(now);  // H2: a request to arm ends any bring-up mode
  // An arming request: only unlatched, with the ESCs ready, and at zero thrust.
  // H2: and with a thrust curve from the host (NO_THRUST_CURVE says when there is none).
  const bool ok = !latched_ && esc_power_.ready() && zero && curve_valid_;
  if (!curve_valid_) ++counters_.arming_refused_no_curve;
  set_flag(proto::kArmThrustNotZero, !zero);
  if (!ok) {
    ++counters_.arm_refused;
    return;
  }
  set_armed(true, proto::kHostRequest, now);
}

void Firmware::on_ack(const proto::Ack& ack) {
  if ((ack.flags & proto::kAckArming) && arming_report_.ack(ack.arming_seq)) ++counters_.acks;
  if ((ack.flags & proto::kAckFault) && fault_report_.ack(ack.fault_seq)) ++counters_.acks;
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
      if (!version_ok_) disarm_latched(proto::kFaultReason, now);
      host_seen_ = version_ok_;
      set_flag(proto::kNoHost, !host_seen_);
      // A host (re)starting its session gets both reports again, until it acknowledges.
      arming_report_.changed();
      fault_report_.changed();
      on_ack(frame.hello.ack);
      send_hello();  // every host HELLO is answered (the host does not answer this one)
      break;
    case proto::MsgType::kHeartbeat:
      on_ack(frame.heartbeat.ack);  // heartbeats do not feed the command watchdog
      break;
    case proto::MsgType::kMotorCommand:
      on_command(frame.motor, now);
      break;
    case proto::MsgType::kSensorConfig:  // H2
      sensors_.set_fusion(frame.sensor_config.fusion, now);
      break;
    case proto::MsgType::kThrustCurve:  // H2
      on_curve(frame.curve);
      break;
    case proto::MsgType::kMotorTest:  // H2
      bringup_.on_motor_test(frame.motor_test, armed_, esc_power_.ready(), config_.curve, now);
      break;
    case proto::MsgType::kEscCalibration:  // H2
      bringup_.on_esc_calibration(frame.esc_cal, armed_, esc_power_.present(), now);
      break;
    default:
      break;
  }
}

void Firmware::apply_outputs(uint32_t now) {
  // The command watchdog: no valid command for the timeout -> stop, latched.
  if (have_command_ && static_cast<uint32_t>(now - last_command_us_) > config_.command_timeout_us) {
    have_command_ = false;
    ++counters_.watchdog_trips;
    set_flag(proto::kFaultCommandTimeout, true);
    disarm_latched(proto::kCommandTimeout, now);
  }
  if (armed_ && !esc_power_.ready()) disarm_latched(proto::kEscPowerLost, now);
  uint16_t out[4];
  const bool run = armed_ && have_command_ && version_ok_ && host_seen_ && esc_power_.ready();
  for (int i = 0; i < 4; ++i) {
    out[i] = run ? config_.curve.pulse_for(thrust_n_[i]) : kEscStopUs;
  }
  // H2: a motor test or an ESC calibration (after a valid HELLO only, as all output)
  if (!run && host_seen_ && bringup_.poll(now)) bringup_.outputs(out);
  bool changed = false;
  for (int i = 0; i < 4; ++i) changed = changed || out[i] != esc_us_[i];
  if (changed) {
    for (int i = 0; i < 4; ++i) esc_us_[i] = out[i];
    hw_.write_esc(esc_us_);
  }
}

void Firmware::loop() {
  const uint32_t start = hw_.micros();
  uint32_t now = start;
  uint8_t buf[64];
  size_t n, budget = config_.rx_bytes_per_pass;
  bool rx_overflow = false;
  while (budget > 0 && (n = hw_.serial_read(buf, budget < sizeof(buf) ? budget : sizeof(buf))) > 0) {
    budget -= n;
    for (size_t i = 0; i < n; ++i) {
      proto::Frame frame;
      proto::DecodeError error;
      size_t nbytes;
      const auto r = decoder_.push(buf[i], &frame, &error, &nbytes);
      if (r == proto::FrameDecoder::Result::kFrame) {
        on_frame(frame, now);
      } else if (r == proto::FrameDecoder::Result::kError && error == proto::DecodeError::kOverlong) {
        rx_overflow = true;   // the receive buffer (one frame) overflowed: bytes lost
      }
    }
  }
  now = hw_.micros();
  if (due(now, next_battery_)) {
    uint16_t mv;
    if (hw_.read_battery_mv(&mv)) {
      battery_mv_ = mv;
      esc_power_.update(mv, now, config_.esc_power_on_mv, config_.esc_power_hysteresis_mv,
                        config_.esc_arming_us);
      send_battery(mv, now);
    }
    next_battery_ = now + config_.battery_period_us;
  }
  set_flag(proto::kEscNotReady, !esc_power_.ready());
  apply_outputs(now);

  poll_sensors();  // H2

  now = hw_.micros();
  if (!host_seen_ && due(now, next_hello_)) send_hello();
  if (due(now, next_heartbeat_)) {
    proto::Frame f;
    f.type = proto::MsgType::kHeartbeat;
    f.heartbeat.stamp_us = now;
    send(f);
    next_heartbeat_ = now + config_.heartbeat_period_us;
  }
  if (due(now, next_arming_)) {
    send_arming();
  } else if (arming_report_.pending && due(now, arming_report_.next_resend)) {
    ++counters_.resends;
    send_arming();
  }
  // The pass's own events, then FAULT if the flags changed (or its period, or a resend).
  const uint32_t pass_us = static_cast<uint32_t>(now - start);
  if (pass_us > counters_.max_pass_us) counters_.max_pass_us = pass_us;
  if (pass_us > window_max_us_) window_max_us_ = pass_us;  // H2: SENSOR_STATUS's window
  const bool overrun = pass_us > config_.loop_overrun_us;
  if (overrun) ++counters_.loop_overruns;
  hold_flag(proto::kLoopOverrun, overrun, &overrun_held_, &overrun_at_, now);
  hold_flag(proto::kRxOverflow, rx_overflow, &rx_overflow_held_, &rx_overflow_at_, now);
  hold_flag(proto::kTxOverflow, tx_drop_event_, &tx_drop_held_, &tx_drop_at_, now);
  tx_drop_event_ = false;
  if (flags_ != sent_flags_) {
    fault_report_.changed();
    send_fault();
  } else if (due(now, next_fault_)) {
    send_fault();
  } else if (fault_report_.pending && due(now, fault_report_.next_resend)) {
    ++counters_.resends;
    send_fault();
  }
  // H2: sensor health on every change and at 1 Hz
  if (sensors_.take_changed() || due(now, next_sensor_status_)) send_sensor_status(now);
  // H2: bring-up status
  set_flag(proto::kBringupActive, bringup_.active());
  if (bringup_.status_due(now)) {
    proto::Frame f;
    f.type = proto::MsgType::kBringupStatus;
    bringup_.status(&f.bringup, now);
    send(f);
  }
  // H2: the status LED (core/led.hpp)
  LedInputs led;
  led.flags = flags_;
  led.host_seen = host_seen_;
  led.armed = armed_;
  led.bringup = bringup_.active();
  const bool on = led_on(led, now);
  if (on != led_) {
    led_ = on;
    hw_.status_led(on);
  }
  drain_tx();
  hw_.watchdog_feed();   // only here: a pass that completed
}

// ---- H2: sensors (core/sensors.hpp) and loop timing ----
void Firmware::poll_sensors() {
  sensors_.poll(hw_.micros(), armed_);
  ImuReading imu;
  uint32_t stamp = 0;
  if (sensors_.take_imu(&imu, &stamp)) {
    proto::Frame f;
    f.type = proto::MsgType::kImu;
    f.imu.stamp_us = stamp;
    for (int i = 0; i < 4; ++i) f.imu.quat_wxyz[i] = imu.quat_wxyz[i];
    for (int i = 0; i < 3; ++i) f.imu.gyro[i] = imu.gyro[i];
    for (int i = 0; i < 3; ++i) f.imu.accel[i] = imu.accel[i];
    f.imu.calibration = imu.calibration;
    send(f);
    ++counters_.imu_samples;
  }
  RangeReading front, left;
  if (sensors_.take_ranges(&front, &left, &stamp)) {
    proto::Frame f;
    f.type = proto::MsgType::kLidar;
    f.lidar.stamp_us = stamp;
    f.lidar.front_mm = front.mm;
    f.lidar.front_status = front.status;
    f.lidar.left_mm = left.mm;
    f.lidar.left_status = left.status;
    send(f);
    ++counters_.lidar_samples;
  }
  flags_ = (flags_ & ~SensorMonitor::kFlags) | sensors_.flags();
  set_flag(proto::kNoThrustCurve, !curve_valid_);
}

void Firmware::on_curve(const proto::ThrustCurveMsg& m) {
  ThrustCurve c;
  // Never while armed: the thrust of the pulses being sent would jump.
  if (armed_ || !curve_from_message(m, &c)) {
    ++counters_.curves_rejected;
    return;
  }
  config_.curve = c;
  curve_id_ = m.curve_id;
  curve_valid_ = true;
  ++counters_.curves_accepted;
}

void Firmware::send_sensor_status(uint32_t now) {
  proto::Frame f;
  f.type = proto::MsgType::kSensorStatus;
  sensors_.status(&f.sensor_status);
  f.sensor_status.stamp_us = now;
  f.sensor_status.loop_max_us =
      static_cast<uint16_t>(window_max_us_ > 0xFFFF ? 0xFFFF : window_max_us_);
  f.sensor_status.loop_overruns = static_cast<uint16_t>(
      counters_.loop_overruns > 0xFFFF ? 0xFFFF : counters_.loop_overruns);
  send(f);
  window_max_us_ = 0;
  next_sensor_status_ = now + config_.sensor_status_period_us;
}

// ---- end H2 ----

}  // namespace fw
}  // namespace qf
