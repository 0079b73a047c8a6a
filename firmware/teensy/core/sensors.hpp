// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// Sensor health: every BNO055 and VL53L0X read is checked (Wire's
// result codes, the VL53L0X timeout, data no live sensor gives: an all-zero quaternion,
// a 0xFFFF range), a failed sensor is reported (FAULT flags, SENSOR_STATUS with the
// cause) and started again after a back-off (1/4 s doubling to 8 s). Starting a sensor
// is a sequence of short steps (Hardware::sensor_start) with the waits between them
// scheduled here, not slept: setup() and the loop never wait for a sensor. Only one
// VL53L0X starts at a time and a VL53L0X that is not up is held in reset (XSHUT low),
// because both answer at 0x29 out of reset. After every start the I2C clock is set
// again (a library begin() calls Wire.begin(), which puts Teensy's Wire back to
// 100 kHz) and checked. The BNO055 offsets are restored from EEPROM at its start and
// saved once it is fully calibrated (disarmed only: reading them stops the fusion for
// ~60 ms). Plain C++17 like the rest of core/; the sketch only maps library and Wire
// results onto the Hardware hooks (firmware.hpp).
#pragma once

#include <cstddef>
#include <cstdint>

#include "protocol.hpp"

namespace qf {
namespace fw {

class Hardware;

// One BNO055 sample in its register units (see proto::ImuSample).
struct ImuReading {
  int16_t quat_wxyz[4] = {16384, 0, 0, 0};
  int16_t gyro[3] = {0, 0, 0};
  int16_t accel[3] = {0, 0, 0};
  uint8_t calibration = 0;
  uint8_t cause = proto::kCauseNone;  // why the read failed (with *ok false)
};

// One VL53L0X reading: range in mm and the ST API's RangeStatus (proto::RangeStatus).
struct RangeReading {
  uint16_t mm = 0;
  uint8_t status = proto::kNoUpdate;
  bool responding = true;             // false: the read failed, `cause` says why
  uint8_t cause = proto::kCauseNone;
};

enum class SensorId : uint8_t { kImu = 0, kTofFront = 1, kTofLeft = 2 };

// What one step of a sensor start says (Hardware::sensor_start).
struct StartStep {
  uint8_t cause = proto::kCauseNone;  // != none: the start failed (the sensor is put off)
  bool done = false;                  // the sensor is up
  bool again = false;                 // call the same step again after wait_us (a poll)
  uint32_t wait_us = 0;               // before the next call
};

// The BNO055's 22 offset registers (ACC_OFFSET_X_LSB 0x55 .. MAG_RADIUS_MSB 0x6A).
constexpr size_t kImuOffsetBytes = 22;
struct ImuOffsets {
  uint8_t bytes[kImuOffsetBytes] = {};
};
// Their EEPROM record: magic "QFC1", the 22 bytes, CRC-16/CCITT-FALSE of both.
constexpr size_t kCalRecordBytes = 4 + kImuOffsetBytes + 2;
constexpr uint32_t kCalRecordAddress = 0;  // EEPROM byte address (Teensy 3.6: 4096 bytes)
void encode_cal_record(const ImuOffsets& offsets, uint8_t out[kCalRecordBytes]);
bool decode_cal_record(const uint8_t in[kCalRecordBytes], ImuOffsets* out);

// What a sensor start needs from the firmware.
struct StartArgs {
  uint8_t fusion = proto::kFusionNdof;
  const ImuOffsets* offsets = nullptr;  // BNO055 offsets to restore (null: none stored)
};

struct SensorTiming {
  uint32_t backoff_min_us = 250000;      // first retry after a failure
  uint32_t backoff_max_us = 8000000;     // doubling up to this
  uint32_t start_deadline_us = 2000000;  // a whole start sequence (BNO055: ~0.7 s)
  uint8_t imu_error_limit = 3;           // consecutive failed IMU reads -> restart it
  uint32_t range_stale_us = 200000;      // an up VL53L0X without a reading (0: no check)
  uint32_t range_period_us = 33000;      // LIDAR frames while both VL53L0X are down
  uint32_t i2c_hz = 400000;              // the bus clock, set again after every start
  uint8_t fusion = proto::kFusionNdof;   // compile-time default (the host may change it)
};

// Whether CALIB_STAT says "fully calibrated" for the fusion mode: NDOF needs sys, gyr,
// acc and mag at 3; IMUPLUS (no magnetometer) gyr and acc (as Adafruit's
// isFullyCalibrated() decides for those modes).
bool fully_calibrated(uint8_t calib_stat, uint8_t fusion);

class SensorMonitor {
 public:
  // The FAULT bits this monitor owns (Firmware replaces them with flags()).
  static constexpr uint32_t kFlags =
      proto::kImuNotResponding | proto::kTofFrontFail | proto::kTofLeftFail | proto::kI2cSlow |
      proto::kSensorRestarting | proto::kImuUncalibrated | proto::kNoCalibrationStored;

  SensorMonitor(Hardware& hw, const SensorTiming& timing);
  // Restore the offsets from EEPROM, schedule every start (none runs here).
  void begin(uint32_t now);
  // One loop pass: the start steps that are due, the reads, the offsets save.
  void poll(uint32_t now, bool armed);
  // A new valid IMU sample (its stamp: micros() just before the read).
  bool take_imu(ImuReading* out, uint32_t* stamp_us);
  // A new LIDAR pair: each up VL53L0X has a fresh reading; a down one is HARDWARE_FAIL.
  bool take_ranges(RangeReading* front, RangeReading* left, uint32_t* stamp_us);
  // The fusion mode the host asked for; a change restarts the BNO055.
  void set_fusion(uint8_t fusion, uint32_t now);

  uint32_t flags() const { return flags_; }
  // SENSOR_STATUS fields (stamp and loop timing are the firmware's).
  void status(proto::SensorStatus* out) const;
  // Whether a state or cause changed since the last call.
  bool take_changed();
  uint8_t state(SensorId id) const { return s_[static_cast<int>(id)].state; }
  uint8_t cause(SensorId id) const { return s_[static_cast<int>(id)].cause; }
  uint32_t i2c_hz_seen() const { return i2c_hz_seen_; }

 private:
  struct Slot {
    uint8_t state = proto::kSensorDown;
    uint8_t cause = proto::kCauseNone;
    uint8_t step = 0;
    uint8_t consecutive = 0;
    bool proven = false;         // a good reading since this start (until then: failing)
    uint16_t errors = 0, starts = 0;
    uint32_t next_us = 0;        // next start step (starting) or attempt (down)
    uint32_t began_us = 0;       // this start's first step
    uint32_t backoff_us = 0;
    uint32_t last_read_us = 0;   // VL53L0X: last reading (staleness)
  };
  void step_start(int i, uint32_t now);
  void fail(int i, uint8_t cause, uint32_t now);
  void read_error(int i, uint8_t cause);
  void poll_imu(uint32_t now, bool armed);
  void poll_range(int i, uint32_t now);
  void check_clock();
  void update_flags();

  Hardware& hw_;
  SensorTiming t_;
  Slot s_[proto::kSensorCount];
  ImuOffsets offsets_;
  bool offsets_valid_ = false;
  uint8_t calibration_ = proto::kCalNone;
  bool saved_ = false;           // offsets saved this boot (at most once)
  uint8_t fusion_;
  uint8_t calib_stat_ = 0;
  bool imu_fresh_ = false;
  uint32_t imu_stamp_ = 0;
  ImuReading imu_;
  bool range_fresh_[2] = {false, false};
  uint32_t range_stamp_ = 0, next_dead_range_us_ = 0;
  RangeReading range_[2];
  uint32_t i2c_hz_seen_ = 0;
  uint32_t flags_ = 0;
  bool changed_ = true;
};

}  // namespace fw
}  // namespace qf
