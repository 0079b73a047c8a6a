// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
#include "sensors.hpp"

#include "firmware.hpp"

namespace qf {
namespace fw {
namespace {

constexpr int kImu = 0;
constexpr uint32_t kCalMagic = 0x31434651u;  // "QFC1" little-endian
// |q|^2 of a BNO055 unit quaternion is 16384^2; a live one is within rounding of it.
constexpr int64_t kQuatNorm2 = 16384LL * 16384LL;

bool due(uint32_t now, uint32_t deadline) { return static_cast<int32_t>(now - deadline) >= 0; }

uint16_t sat_inc(uint16_t v) { return v == 0xFFFF ? v : static_cast<uint16_t>(v + 1); }

uint32_t sensor_flag(int i) {
  switch (i) {
    case 0: return proto::kImuNotResponding;
    case 1: return proto::kTofFrontFail;
    default: return proto::kTofLeftFail;
  }
}

}  // namespace

void encode_cal_record(const ImuOffsets& offsets, uint8_t out[kCalRecordBytes]) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<uint8_t>((kCalMagic >> (8 * i)) & 0xFF);
  for (size_t i = 0; i < kImuOffsetBytes; ++i) out[4 + i] = offsets.bytes[i];
  const uint16_t crc = proto::crc16_ccitt_false(out, 4 + kImuOffsetBytes);
  out[4 + kImuOffsetBytes] = static_cast<uint8_t>(crc & 0xFF);
  out[5 + kImuOffsetBytes] = static_cast<uint8_t>(crc >> 8);
}

bool decode_cal_record(const uint8_t in[kCalRecordBytes], ImuOffsets* out) {
  uint32_t magic = 0;
  for (int i = 0; i < 4; ++i) magic |= static_cast<uint32_t>(in[i]) << (8 * i);
  const uint16_t crc = static_cast<uint16_t>(in[4 + kImuOffsetBytes] |
                                             (in[5 + kImuOffsetBytes] << 8));
  if (magic != kCalMagic || crc != proto::crc16_ccitt_false(in, 4 + kImuOffsetBytes)) {
    return false;  // never written (erased EEPROM reads 0xFF) or corrupted
  }
  for (size_t i = 0; i < kImuOffsetBytes; ++i) out->bytes[i] = in[4 + i];
  return true;
}

bool fully_calibrated(uint8_t calib_stat, uint8_t fusion) {
  const int sys = (calib_stat >> 6) & 3, gyr = (calib_stat >> 4) & 3;
  const int acc = (calib_stat >> 2) & 3, mag = calib_stat & 3;
  if (fusion == proto::kFusionImuPlus) return gyr == 3 && acc == 3;
  return sys == 3 && gyr == 3 && acc == 3 && mag == 3;
}

SensorMonitor::SensorMonitor(Hardware& hw, const SensorTiming& timing)
    : hw_(hw), t_(timing), fusion_(timing.fusion) {}

void SensorMonitor::begin(uint32_t now) {
  uint8_t rec[kCalRecordBytes];
  offsets_valid_ = hw_.eeprom_read(kCalRecordAddress, rec, sizeof rec) &&
                   decode_cal_record(rec, &offsets_);
  for (int i = 0; i < proto::kSensorCount; ++i) {
    s_[i] = Slot();
    s_[i].backoff_us = t_.backoff_min_us;
    s_[i].next_us = now;
    hw_.sensor_off(static_cast<SensorId>(i));  // both VL53L0X in reset before either starts
  }
  hw_.i2c_set_clock(t_.i2c_hz);
  check_clock();
  next_dead_range_us_ = now;  // every deadline from now: micros() may be near its wrap
  changed_ = true;
  update_flags();
}

void SensorMonitor::fail(int i, uint8_t cause, uint32_t now) {
  Slot& s = s_[i];
  // Off at once: a VL53L0X whose start failed must not stay at 0x29 (XSHUT high), where
  // the next one to start would collide with it.
  hw_.sensor_off(static_cast<SensorId>(i));
  s.state = proto::kSensorDown;
  s.cause = cause;
  s.proven = false;
  s.step = 0;
  s.consecutive = 0;
  s.next_us = now + s.backoff_us;
  s.backoff_us = s.backoff_us >= t_.backoff_max_us / 2 ? t_.backoff_max_us : s.backoff_us * 2;
  if (i == kImu) imu_fresh_ = false;
  else range_fresh_[i - 1] = false;
  changed_ = true;
}

void SensorMonitor::read_error(int i, uint8_t cause) {
  Slot& s = s_[i];
  s.errors = sat_inc(s.errors);
  if (s.cause != cause) changed_ = true;
  s.cause = cause;
}

void SensorMonitor::check_clock() {
  const uint32_t hz = hw_.i2c_clock_hz();
  if (hz != i2c_hz_seen_) changed_ = true;
  i2c_hz_seen_ = hz;
}

void SensorMonitor::step_start(int i, uint32_t now) {
  Slot& s = s_[i];
  if (s.state == proto::kSensorDown) {
    s.state = proto::kSensorStarting;
    s.step = 0;
    s.began_us = now;
    s.starts = sat_inc(s.starts);
    changed_ = true;
  }
  if (static_cast<uint32_t>(now - s.began_us) > t_.start_deadline_us) {
    fail(i, proto::kCauseStartTimeout, now);
    return;
  }
  StartArgs args;
  args.fusion = fusion_;
  args.offsets = offsets_valid_ ? &offsets_ : nullptr;
  const StartStep r = hw_.sensor_start(static_cast<SensorId>(i), s.step, args);
  const uint32_t after = hw_.micros();
  // A step may have called Wire.begin() (a library begin(), or clearing a stuck bus),
  // which puts Teensy's Wire back to 100 kHz: set the clock again after every step (a
  // register write), so the other sensors never run at 100 kHz meanwhile.
  hw_.i2c_set_clock(t_.i2c_hz);
  check_clock();
  if (r.cause != proto::kCauseNone) {
    fail(i, r.cause, after);
    return;
  }
  if (r.done) {
    s.state = proto::kSensorUp;
    s.cause = proto::kCauseNone;
    s.step = 0;
    s.consecutive = 0;
    s.backoff_us = t_.backoff_min_us;
    s.last_read_us = after;
    if (i == kImu && offsets_valid_ && calibration_ == proto::kCalNone) {
      calibration_ = proto::kCalRestored;
    }
    changed_ = true;
    return;
  }
  if (!r.again) ++s.step;
  s.next_us = after + r.wait_us;
}

void SensorMonitor::poll_imu(uint32_t now, bool armed) {
  Slot& s = s_[kImu];
  ImuReading r;
  bool ok = true;
  const uint32_t stamp = now;
  if (!hw_.read_imu(&r, &ok)) return;
  uint8_t cause = proto::kCauseNone;
  if (!ok) {
    cause = r.cause != proto::kCauseNone ? r.cause : static_cast<uint8_t>(proto::kCauseI2cBus);
  } else {
    int64_t n2 = 0;
    bool zero = true;
    for (int k = 0; k < 4; ++k) {
      n2 += static_cast<int64_t>(r.quat_wxyz[k]) * r.quat_wxyz[k];
      zero = zero && r.quat_wxyz[k] == 0;
    }
    // A BNO055 whose I2C reads fail inside the library gives zeros; a fusion output is
    // a unit quaternion (within a few LSB): anything else is not a sample.
    if (zero) cause = proto::kCauseStuckData;
    else if (n2 < kQuatNorm2 / 2 || n2 > kQuatNorm2 * 3 / 2) cause = proto::kCauseBadData;
  }
  if (cause != proto::kCauseNone) {
    read_error(kImu, cause);
    if (++s.consecutive >= t_.imu_error_limit) fail(kImu, cause, hw_.micros());
    return;
  }
  if (s.consecutive != 0 || s.cause != proto::kCauseNone) changed_ = true;
  s.consecutive = 0;
  s.cause = proto::kCauseNone;
  s.proven = true;
  imu_ = r;
  imu_stamp_ = stamp;
  imu_fresh_ = true;
  calib_stat_ = r.calibration;
  // Save the offsets once per boot when fully calibrated (restored ones too: the BNO055
  // refines them), never while armed (reading them takes it out of fusion for ~30 ms).
  if (!armed && !saved_ && fully_calibrated(r.calibration, fusion_)) {
    ImuOffsets o;
    saved_ = true;  // one attempt: a failed one is not retried at every sample
    if (hw_.imu_read_offsets(&o)) {
      uint8_t rec[kCalRecordBytes];
      encode_cal_record(o, rec);
      if (hw_.eeprom_write(kCalRecordAddress, rec, sizeof rec)) {
        offsets_ = o;
        offsets_valid_ = true;
        calibration_ = proto::kCalSaved;
        changed_ = true;
      }
    }
  }
}

void SensorMonitor::poll_range(int i, uint32_t now) {
  Slot& s = s_[i];
  RangeReading r;
  if (!hw_.read_range(static_cast<SensorId>(i), &r)) {
    if (t_.range_stale_us != 0 && static_cast<uint32_t>(now - s.last_read_us) > t_.range_stale_us) {
      read_error(i, proto::kCauseRangeTimeout);  // never "ready" again: a silent sensor
      fail(i, proto::kCauseRangeTimeout, now);
    }
    return;
  }
  uint8_t cause = proto::kCauseNone;
  if (!r.responding) cause = r.cause != proto::kCauseNone ? r.cause : static_cast<uint8_t>(proto::kCauseI2cBus);
  // 0xFFFF is what a read of a sensor that does not answer gives (Wire's read() is -1):
  // no VL53L0X measures it (out of range is 8190).
  else if (r.mm == 0xFFFF) cause = proto::kCauseStuckData;
  if (cause != proto::kCauseNone) {
    read_error(i, cause);
    fail(i, cause, hw_.micros());  // a VL53L0X is restarted at once (XSHUT, new address)
    return;
  }
  s.last_read_us = now;
  if (!s.proven) changed_ = true;
  s.proven = true;
  range_[i - 1] = r;
  range_fresh_[i - 1] = true;
}

void SensorMonitor::poll(uint32_t now, bool armed) {
  // Starts: the BNO055 whenever due; one VL53L0X at a time (both are at 0x29 from reset).
  bool tof_starting = false;
  for (int i = 1; i < proto::kSensorCount; ++i) {
    tof_starting = tof_starting || s_[i].state == proto::kSensorStarting;
  }
  for (int i = 0; i < proto::kSensorCount; ++i) {
    Slot& s = s_[i];
    if (s.state == proto::kSensorUp || !due(now, s.next_us)) continue;
    if (i > 0 && s.state == proto::kSensorDown && tof_starting) continue;
    step_start(i, now);
    if (i > 0 && s_[i].state == proto::kSensorStarting) tof_starting = true;
    now = hw_.micros();
  }
  if (s_[kImu].state == proto::kSensorUp) poll_imu(hw_.micros(), armed);
  for (int i = 1; i < proto::kSensorCount; ++i) {
    if (s_[i].state == proto::kSensorUp) poll_range(i, hw_.micros());
  }
  update_flags();
}

bool SensorMonitor::take_imu(ImuReading* out, uint32_t* stamp_us) {
  if (!imu_fresh_) return false;
  imu_fresh_ = false;
  *out = imu_;
  *stamp_us = imu_stamp_;
  return true;
}

bool SensorMonitor::take_ranges(RangeReading* front, RangeReading* left, uint32_t* stamp_us) {
  const uint32_t now = hw_.micros();
  bool any_up = false, all_fresh = true;
  for (int k = 0; k < 2; ++k) {
    if (s_[1 + k].state != proto::kSensorUp) continue;
    any_up = true;
    all_fresh = all_fresh && range_fresh_[k];
  }
  if (any_up ? !all_fresh : !due(now, next_dead_range_us_)) return false;
  // Both down: a frame at the ranging rate saying so, not one every loop pass.
  next_dead_range_us_ = now + t_.range_period_us;
  RangeReading* out[2] = {front, left};
  for (int k = 0; k < 2; ++k) {
    if (s_[1 + k].state == proto::kSensorUp) {
      *out[k] = range_[k];
    } else {
      *out[k] = RangeReading();
      out[k]->mm = range_[k].mm;
      out[k]->status = proto::kHardwareFail;
      out[k]->responding = false;
      out[k]->cause = s_[1 + k].cause;
    }
    range_fresh_[k] = false;
  }
  *stamp_us = now;
  return true;
}

void SensorMonitor::set_fusion(uint8_t fusion, uint32_t now) {
  if (fusion > proto::kFusionImuPlus || fusion == fusion_) return;
  fusion_ = fusion;
  // A restart applies it (the mode is set at the end of the BNO055's start), at once.
  Slot& s = s_[kImu];
  const uint32_t backoff = s.backoff_us;
  fail(kImu, proto::kCauseNone, now);
  s.backoff_us = backoff;
  s.next_us = now;
}

void SensorMonitor::update_flags() {
  uint32_t f = 0;
  bool starting = false;
  for (int i = 0; i < proto::kSensorCount; ++i) {
    const Slot& s = s_[i];
    const bool failing = s.state != proto::kSensorUp || !s.proven || s.consecutive > 0;
    if (failing) f |= sensor_flag(i);
    starting = starting || s.state == proto::kSensorStarting;
  }
  if (starting) f |= proto::kSensorRestarting;
  if (i2c_hz_seen_ != 0 && i2c_hz_seen_ != t_.i2c_hz) f |= proto::kI2cSlow;
  if (s_[kImu].state == proto::kSensorUp && !fully_calibrated(calib_stat_, fusion_)) {
    f |= proto::kImuUncalibrated;
  }
  if (!offsets_valid_) f |= proto::kNoCalibrationStored;
  flags_ = f;
}

void SensorMonitor::status(proto::SensorStatus* out) const {
  for (int i = 0; i < proto::kSensorCount; ++i) {
    out->sensor[i].state = s_[i].state;
    out->sensor[i].cause = s_[i].cause;
    out->sensor[i].errors = s_[i].errors;
    out->sensor[i].starts = s_[i].starts;
  }
  out->i2c_khz = static_cast<uint16_t>(i2c_hz_seen_ / 1000);
  out->fusion = fusion_;
  out->calibration = calibration_;
}

bool SensorMonitor::take_changed() {
  const bool c = changed_;
  changed_ = false;
  return c;
}

}  // namespace fw
}  // namespace qf
