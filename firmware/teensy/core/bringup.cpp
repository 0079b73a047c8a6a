// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
#include "bringup.hpp"

#include "firmware.hpp"

namespace qf {
namespace fw {
namespace {

bool same_request(const proto::MotorTest& a, const proto::MotorTest& b) {
  return a.motor == b.motor && a.by_thrust == b.by_thrust && a.value == b.value &&
         a.duration_ms == b.duration_ms && a.limit_mn == b.limit_mn;
}

}  // namespace

void Bringup::refuse(uint8_t result) {
  if (active()) stop(result);  // a bad request also stops what runs: never guess
  result_ = result;
  changed_ = true;
}

void Bringup::stop(uint8_t result) {
  ended_test_ = mode_ == proto::kBringupMotorTest;
  ended_esc_mode_ = mode_ == proto::kBringupMotorTest ? static_cast<uint8_t>(proto::kBringupIdle)
                                                      : mode_;
  mode_ = proto::kBringupIdle;
  motor_ = 0;
  pulse_us_ = kEscStopUs;
  result_ = result;
  changed_ = true;
}

void Bringup::on_motor_test(const proto::MotorTest& m, bool armed, bool esc_ready,
                            const ThrustCurve& curve, uint32_t now) {
  if (m.motor == 0) {  // stop
    if (active()) stop(proto::kBringupAborted);
    ended_test_ = false;
    return;
  }
  if (mode_ == proto::kBringupMotorTest && same_request(m, request_)) {
    last_request_us_ = now;  // the host's repeat: the link is alive, nothing else changes
    return;
  }
  if (!active() && ended_test_ && same_request(m, request_)) return;  // a stale repeat
  ended_test_ = false;
  if (m.confirm != proto::kBringupConfirm) return refuse(proto::kBringupRefusedConfirm);
  if (armed) return refuse(proto::kBringupRefusedArmed);
  if (mode_ == proto::kBringupEscHigh || mode_ == proto::kBringupEscLow || !esc_ready ||
      m.duration_ms == 0 || static_cast<uint32_t>(m.duration_ms) * 1000u > lim_.motor_test_max_us) {
    return refuse(proto::kBringupRefusedBadRequest);
  }
  // The limit: the request's, never above the firmware's own; as a pulse on the curve.
  if (m.limit_mn > lim_.motor_test_max_mn) return refuse(proto::kBringupRefusedLimit);
  const uint16_t max_pulse = curve.pulse_for(static_cast<float>(proto::mn_si(m.limit_mn)));
  uint16_t pulse;
  if (m.by_thrust) {
    if (m.value > m.limit_mn) return refuse(proto::kBringupRefusedLimit);
    pulse = curve.pulse_for(static_cast<float>(proto::mn_si(m.value)));
  } else {
    if (m.value < kEscStopUs || m.value > kEscMaxUs) {
      return refuse(proto::kBringupRefusedBadRequest);
    }
    if (m.value > max_pulse) return refuse(proto::kBringupRefusedLimit);
    pulse = m.value;
  }
  mode_ = proto::kBringupMotorTest;
  motor_ = m.motor;
  pulse_us_ = pulse;
  request_ = m;
  started_us_ = last_request_us_ = now;
  limit_us_ = static_cast<uint32_t>(m.duration_ms) * 1000u;
  result_ = proto::kBringupRunning;
  changed_ = true;
  next_status_us_ = now;
}

void Bringup::on_esc_calibration(const proto::EscCalibration& m, bool armed, bool esc_power,
                                 uint32_t now) {
  if (m.stage == 0) {
    if (active()) stop(proto::kBringupAborted);
    ended_esc_mode_ = proto::kBringupIdle;
    return;
  }
  const uint8_t mode = m.stage == 1 ? proto::kBringupEscHigh : proto::kBringupEscLow;
  if (mode == mode_) {
    last_request_us_ = now;  // keepalive
    return;
  }
  if (!active() && mode == ended_esc_mode_) return;  // a stale repeat of what ended
  ended_esc_mode_ = proto::kBringupIdle;
  if (m.confirm != proto::kBringupConfirm) return refuse(proto::kBringupRefusedConfirm);
  if (armed) return refuse(proto::kBringupRefusedArmed);
  // The low stage only follows the high one (it is what stores the range).
  if (mode_ == proto::kBringupMotorTest ||
      (mode == proto::kBringupEscLow && mode_ != proto::kBringupEscHigh) ||
      (mode == proto::kBringupEscHigh && esc_power)) {
    return refuse(proto::kBringupRefusedBadRequest);
  }
  mode_ = mode;
  motor_ = 0;
  pulse_us_ = mode == proto::kBringupEscHigh ? kEscMaxUs : kEscStopUs;
  started_us_ = last_request_us_ = now;
  limit_us_ = mode == proto::kBringupEscHigh ? lim_.esc_high_max_us : lim_.esc_low_us;
  result_ = proto::kBringupRunning;
  changed_ = true;
  next_status_us_ = now;
}

void Bringup::on_arm_request(uint32_t now) {
  (void)now;
  if (active()) stop(proto::kBringupAborted);
}

bool Bringup::poll(uint32_t now) {
  if (!active()) return false;
  if (static_cast<uint32_t>(now - started_us_) >= limit_us_) {
    // The low stage of a calibration ends by itself (done); anything else at its limit.
    stop(mode_ == proto::kBringupEscLow || mode_ == proto::kBringupMotorTest
             ? proto::kBringupDone
             : proto::kBringupStoppedTimeLimit);
    return false;
  }
  if (static_cast<uint32_t>(now - last_request_us_) > lim_.keepalive_us) {
    stop(proto::kBringupStoppedLinkLoss);
    return false;
  }
  return true;
}

void Bringup::outputs(uint16_t out[4]) const {
  for (int i = 0; i < 4; ++i) {
    const bool driven = mode_ == proto::kBringupEscHigh || mode_ == proto::kBringupEscLow ||
                        (mode_ == proto::kBringupMotorTest && motor_ == i + 1);
    out[i] = driven ? pulse_us_ : kEscStopUs;
  }
}

bool Bringup::status_due(uint32_t now) const {
  return changed_ || (active() && static_cast<int32_t>(now - next_status_us_) >= 0);
}

void Bringup::status(proto::BringupStatus* out, uint32_t now) {
  out->stamp_us = now;
  out->mode = mode_;
  out->motor = motor_;
  out->pulse_us = active() ? pulse_us_ : static_cast<uint16_t>(kEscStopUs);
  const uint32_t left = active() && limit_us_ > now - started_us_ ? limit_us_ - (now - started_us_)
                                                                  : 0;
  out->remaining_ms = static_cast<uint16_t>(left / 1000 > 0xFFFF ? 0xFFFF : left / 1000);
  out->result = result_;
  changed_ = false;
  next_status_us_ = now + lim_.status_period_us;
}

}  // namespace fw
}  // namespace qf
