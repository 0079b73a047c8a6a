// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// Bring-up modes: a props-off motor test and the ESC throttle-range
// calibration, driven by the host (MOTOR_TEST, ESC_CALIBRATION) and guarded here so that
// neither can spin a rotor by accident: a confirmation word ("PROP": the props are off),
// only while the flight path is disarmed, a thrust limit (the request's and the
// firmware's own), a hard time limit, and a stop when the host's requests stop coming
// (it repeats them at 10 Hz; 300 ms without one is link loss). A MOTOR_COMMAND with
// armed = 1 ends any bring-up mode. A request that has ended is not started again by
// its repeats: the host must ask for something else (or stop) first. Plain C++17; Firmware owns one and reports it in
// BRINGUP_STATUS frames and the BRINGUP_ACTIVE fault bit.
#pragma once

#include <cstdint>

#include "protocol.hpp"

namespace qf {
namespace fw {

struct ThrustCurve;

struct BringupLimits {
  uint32_t motor_test_max_us = 5000000;   // hard limit of one motor test (and its request)
  uint16_t motor_test_max_mn = 4000;      // the firmware's own props-off cap: half of 8 N
  uint32_t keepalive_us = 300000;         // no request for this long: link loss, stop
  uint32_t esc_high_max_us = 20000000;    // max-pulse stage of an ESC calibration
  uint32_t esc_low_us = 4000000;          // stop-pulse stage: the ESCs store the range
  uint32_t status_period_us = 100000;     // BRINGUP_STATUS while active
};

class Bringup {
 public:
  explicit Bringup(const BringupLimits& limits) : lim_(limits) {}
  // A MOTOR_TEST from the host. `armed`: the flight path's state; `esc_ready`: the ESCs
  // finished their own arming; `curve`: for thrust -> pulse and the limit.
  void on_motor_test(const proto::MotorTest& m, bool armed, bool esc_ready,
                     const ThrustCurve& curve, uint32_t now);
  // `esc_power`: the battery divider sees the ESCs' supply. The 2000 us stage starts only
  // without it: a powered, calibrated ESC takes 2000 us as full throttle.
  void on_esc_calibration(const proto::EscCalibration& m, bool armed, bool esc_power,
                          uint32_t now);
  // The flight path asked to arm: any bring-up mode ends (ABORTED).
  void on_arm_request(uint32_t now);
  // Time: the hard limits and link loss. Returns true while it drives the ESCs.
  bool poll(uint32_t now);
  // The pulses to write while active (the others at stop).
  void outputs(uint16_t out[4]) const;
  bool active() const { return mode_ != proto::kBringupIdle; }
  // A BRINGUP_STATUS is due (a change, or the period while active).
  bool status_due(uint32_t now) const;
  void status(proto::BringupStatus* out, uint32_t now);
  uint8_t result() const { return result_; }

 private:
  void stop(uint8_t result);
  void refuse(uint8_t result);

  BringupLimits lim_;
  uint8_t mode_ = proto::kBringupIdle;
  uint8_t motor_ = 0;            // 1..4 (motor test), 0: all (ESC calibration)
  uint16_t pulse_us_ = 0;
  uint8_t result_ = proto::kBringupDone;
  uint32_t started_us_ = 0, limit_us_ = 0, last_request_us_ = 0;
  proto::MotorTest request_;     // the running test (a repeat of it is a keepalive)
  // What ended last: its repeats are stale (the host had not seen the end yet) and never
  // start it again; a stop request or another request clears this.
  bool ended_test_ = false;
  uint8_t ended_esc_mode_ = proto::kBringupIdle;
  bool changed_ = false;
  uint32_t next_status_us_ = 0;
};

}  // namespace fw
}  // namespace qf
