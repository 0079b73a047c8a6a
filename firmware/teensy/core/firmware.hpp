// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The Teensy's logic behind a small hardware interface: the handshake, sensor frames,
// the command watchdog, arming and the thrust curve (docs/teensy_protocol.md). Plain
// C++17, no Arduino, no heap: the sketch (quadfloat_teensy/) implements Hardware with
// the BNO055, VL53L0X and ESC drivers; host/teensy_host.cpp implements it with a pty and
// simulated sensors, so the same Firmware runs against the Python bridge in the tests.
#pragma once

#include <cstddef>
#include <cstdint>

#include "protocol.hpp"

namespace qf {
namespace fw {

constexpr uint8_t kVersionMajor = 0;
constexpr uint8_t kVersionMinor = 1;
constexpr uint8_t kVersionPatch = 0;
// The build id in HELLO: a hash of the firmware's sources, given by the build
// (-DQF_FIRMWARE_ID=0x...u: quadfloat_ros/bridge/firmware_build.py computes it for the
// host build and the cross build alike); 0 = unknown (a build that did not set it).
#ifndef QF_FIRMWARE_ID
#define QF_FIRMWARE_ID 0u
#endif
constexpr uint32_t kFirmwareId = QF_FIRMWARE_ID;

// One BNO055 sample in its register units (see proto::ImuSample).
struct ImuReading {
  int16_t quat_wxyz[4] = {16384, 0, 0, 0};
  int16_t gyro[3] = {0, 0, 0};
  int16_t accel[3] = {0, 0, 0};
  uint8_t calibration = 0;
};

// One VL53L0X reading: range in mm and the ST API's RangeStatus (proto::RangeStatus).
struct RangeReading {
  uint16_t mm = 0;
  uint8_t status = proto::kNoUpdate;
  bool responding = true;   // false: the sensor did not answer on I2C
};

// What the firmware needs of the board. Every call returns at once (no blocking I/O).
class Hardware {
 public:
  virtual ~Hardware() = default;
  virtual uint32_t micros() = 0;
  // A new IMU sample when one is due and read (false: none due, or *ok false: no answer).
  virtual bool read_imu(ImuReading* out, bool* ok) = 0;
  // A new pair of ranges when both measurements completed (false: none yet).
  virtual bool read_ranges(RangeReading* front, RangeReading* left) = 0;
  // ESC pulse widths, µs (kEscStopUs = stop), motor_1 .. motor_4.
  virtual void write_esc(const uint16_t pulse_us[4]) = 0;
  virtual bool esc_ready() { return true; }
  // Bytes from the host (at most cap; 0 if none) and to it (all of them or none).
  virtual size_t serial_read(uint8_t* buf, size_t cap) = 0;
  virtual void serial_write(const uint8_t* buf, size_t len) = 0;
};

// ESC pulse range (PWM/OneShot125 scaled: the Airbot Typhoon 32's BLHeli_32 calibrated
// to 1000..2000 µs).
constexpr uint16_t kEscStopUs = 1000;
constexpr uint16_t kEscMaxUs = 2000;

// Thrust (N) -> ESC pulse (µs): a monotonic piecewise-linear table, clamped. The default
// is T = T_max ((u - 1000) / 1000)^2 with T_max = 8 N (docs/model.md: RS2205-2600KV, 5"
// prop, 4S; a fixed-pitch prop's thrust goes with rpm^2, rpm roughly with throttle),
// sampled at 11 points; replace it with a thrust-stand measurement of the real motors.
struct ThrustCurve {
  static constexpr int kPoints = 11;
  float thrust_n[kPoints];
  uint16_t pulse_us[kPoints];
  // The pulse giving `thrust_n`; 0 (or below, or NaN) -> stop, >= the last point -> max.
  uint16_t pulse_for(float thrust) const;
  // The thrust of a pulse (the table's forward direction), N.
  float thrust_for(uint16_t pulse) const;
  float max_thrust_n() const { return thrust_n[kPoints - 1]; }
};
ThrustCurve default_thrust_curve();

struct Config {
  uint32_t command_timeout_us = 100000;   // watchdog: no valid command for this -> stop
  uint32_t heartbeat_period_us = 100000;  // 10 Hz
  uint32_t hello_period_us = 1000000;     // until the host's HELLO
  uint32_t arming_period_us = 100000;     // ARMING_STATE at 10 Hz and on each change
  uint32_t fault_period_us = 1000000;     // FAULT at 1 Hz and on each change
  uint32_t firmware_id = kFirmwareId;
  ThrustCurve curve = default_thrust_curve();
};

struct Counters {
  uint32_t commands_valid = 0, commands_ignored = 0, commands_clamped = 0;
  uint32_t watchdog_trips = 0, host_hellos = 0, frames_sent = 0;
  uint32_t imu_samples = 0, lidar_samples = 0;
};

class Firmware {
 public:
  Firmware(Hardware& hw, const Config& config);
  // Boot: stop the ESCs, say HELLO.
  void begin();
  // One pass of the main loop: serial in, sensors, watchdog, ESCs, periodic frames.
  void loop();

  bool armed() const { return armed_; }
  uint32_t flags() const { return flags_; }
  const uint16_t* esc_us() const { return esc_us_; }
  const float* thrust_n() const { return thrust_n_; }
  const Counters& counters() const { return counters_; }
  const proto::DecoderStats& rx_stats() const { return decoder_.stats(); }

 private:
  void send(proto::Frame& frame);
  void send_hello();
  void send_arming();
  void send_fault();
  void on_frame(const proto::Frame& frame, uint32_t now);
  void on_command(const proto::MotorCommand& cmd, uint32_t now);
  void set_armed(bool armed, uint8_t reason, uint32_t now);
  void set_flag(uint32_t flag, bool on);
  void apply_outputs(uint32_t now);

  Hardware& hw_;
  Config config_;
  proto::FrameDecoder decoder_;
  proto::SequenceTracker rx_seq_;
  Counters counters_;
  uint16_t tx_seq_ = 0;
  bool host_seen_ = false;       // a host HELLO with our version arrived
  bool version_ok_ = true;
  bool armed_ = false;
  uint8_t arm_reason_ = proto::kBoot;
  bool have_command_ = false;
  uint32_t last_command_us_ = 0;
  float thrust_n_[4] = {0, 0, 0, 0};      // commanded (clamped), before the curve
  uint16_t esc_us_[4] = {kEscStopUs, kEscStopUs, kEscStopUs, kEscStopUs};
  uint32_t flags_ = 0;
  uint32_t sent_flags_ = 0;
  uint32_t next_heartbeat_ = 0, next_hello_ = 0, next_arming_ = 0, next_fault_ = 0;
};

}  // namespace fw
}  // namespace qf
