// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// Quad-float Teensy 3.6 firmware: the hardware side of qf::fw::Firmware
// (../core/firmware.hpp). Everything the bridge talks to (handshake, frames, the command
// watchdog, arming, the thrust curve) is in ../core and ../protocol, plain C++ that the
// tests build and run on the host; this file is only the board: the BNO055 (I2C, NDOF
// fusion), the two VL53L0X (I2C, addresses set through their XSHUT pins), the four ESC
// outputs (400 Hz PWM, 1000..2000 us) and USB serial.
//
// Libraries (Arduino library manager): "Adafruit BNO055" (and its dependency "Adafruit
// Unified Sensor"), "VL53L0X" by Pololu. Build: see ../README.md (Teensyduino or
// arduino-cli with --library ../protocol --library ../core).
//
// NOT VERIFIED: this file has not been compiled with the Teensy toolchain nor run on a
// Teensy (no hardware here). Pins and I2C wiring below are assumptions to check against
// the vehicle.
#include <Adafruit_BNO055.h>
#include <VL53L0X.h>
#include <Wire.h>

#include "firmware.hpp"

namespace {

// ---- wiring (check against the vehicle) ---------------------------------------------
constexpr uint8_t kEscPins[4] = {2, 3, 4, 5};   // motor_1 .. motor_4 (FTM0 PWM pins)
constexpr uint8_t kXshutFront = 6;              // VL53L0X front XSHUT
constexpr uint8_t kXshutLeft = 7;               // VL53L0X left XSHUT
constexpr uint8_t kAddrFront = 0x30;            // assigned at boot (default 0x29)
constexpr uint8_t kAddrLeft = 0x31;
constexpr uint32_t kImuPeriodUs = 10000;        // 100 Hz (BNO055 fusion output rate)
constexpr uint32_t kTofBudgetUs = 30000;        // 33 Hz ranging
constexpr uint32_t kEscFrequencyHz = 400;
constexpr uint32_t kEscArmingUs = 3000000;      // stop pulses for 3 s: ESC arming tones
constexpr uint32_t kPwmBits = 16;

class TeensyHardware : public qf::fw::Hardware {
 public:
  void begin() {
    for (uint8_t pin : kEscPins) {
      analogWriteFrequency(pin, kEscFrequencyHz);
    }
    analogWriteResolution(kPwmBits);
    const uint16_t stop[4] = {qf::fw::kEscStopUs, qf::fw::kEscStopUs, qf::fw::kEscStopUs,
                              qf::fw::kEscStopUs};
    write_esc(stop);
    boot_us_ = ::micros();

    Wire.begin();
    Wire.setClock(400000);
    imu_ok_ = bno_.begin(OPERATION_MODE_NDOF);
    if (imu_ok_) bno_.setExtCrystalUse(true);

    // Both VL53L0X answer at 0x29 after reset: wake one at a time and move it.
    pinMode(kXshutFront, OUTPUT);
    pinMode(kXshutLeft, OUTPUT);
    digitalWrite(kXshutFront, LOW);
    digitalWrite(kXshutLeft, LOW);
    delay(10);
    front_ok_ = start_tof(front_, kXshutFront, kAddrFront);
    left_ok_ = start_tof(left_, kXshutLeft, kAddrLeft);
  }

  uint32_t micros() override { return ::micros(); }

  bool read_imu(qf::fw::ImuReading* out, bool* ok) override {
    const uint32_t now = ::micros();
    if (static_cast<uint32_t>(now - last_imu_us_) < kImuPeriodUs) return false;
    last_imu_us_ += kImuPeriodUs;
    if (static_cast<uint32_t>(now - last_imu_us_) > kImuPeriodUs) last_imu_us_ = now;
    *ok = imu_ok_;
    if (!imu_ok_) return true;
    // The library scales the registers (quaternion / 2^14, gyro / 16 dps, accel / 100
    // m/s^2); scaling back gives the register integers exactly.
    const imu::Quaternion q = bno_.getQuat();
    const imu::Vector<3> g = bno_.getVector(Adafruit_BNO055::VECTOR_GYROSCOPE);
    const imu::Vector<3> a = bno_.getVector(Adafruit_BNO055::VECTOR_ACCELEROMETER);
    out->quat_wxyz[0] = static_cast<int16_t>(lround(q.w() * 16384.0));
    out->quat_wxyz[1] = static_cast<int16_t>(lround(q.x() * 16384.0));
    out->quat_wxyz[2] = static_cast<int16_t>(lround(q.y() * 16384.0));
    out->quat_wxyz[3] = static_cast<int16_t>(lround(q.z() * 16384.0));
    for (int i = 0; i < 3; ++i) {
      out->gyro[i] = static_cast<int16_t>(lround(g[i] * 16.0));
      out->accel[i] = static_cast<int16_t>(lround(a[i] * 100.0));
    }
    uint8_t sys = 0, gyr = 0, acc = 0, mag = 0;
    bno_.getCalibration(&sys, &gyr, &acc, &mag);
    out->calibration = static_cast<uint8_t>(sys << 6 | gyr << 4 | acc << 2 | mag);
    return true;
  }

  bool read_ranges(qf::fw::RangeReading* front, qf::fw::RangeReading* left) override {
    poll_tof(front_, front_ok_, &front_reading_, &front_new_);
    poll_tof(left_, left_ok_, &left_reading_, &left_new_);
    if (!(front_new_ && left_new_)) return false;
    front_new_ = left_new_ = false;
    *front = front_reading_;
    *left = left_reading_;
    return true;
  }

  void write_esc(const uint16_t pulse_us[4]) override {
    const uint32_t period_us = 1000000 / kEscFrequencyHz;
    for (int i = 0; i < 4; ++i) {
      const uint32_t duty = (static_cast<uint32_t>(pulse_us[i]) << kPwmBits) / period_us;
      analogWrite(kEscPins[i], duty);
    }
  }

  bool esc_ready() override {
    return static_cast<uint32_t>(::micros() - boot_us_) >= kEscArmingUs;
  }

  size_t serial_read(uint8_t* buf, size_t cap) override {
    const int n = Serial.available();
    if (n <= 0) return 0;
    return Serial.readBytes(reinterpret_cast<char*>(buf), n < static_cast<int>(cap) ? n : cap);
  }

  void serial_write(const uint8_t* buf, size_t len) override {
    // Never block the loop: no host reading -> the frame is dropped.
    if (Serial.availableForWrite() >= static_cast<int>(len)) Serial.write(buf, len);
  }

 private:
  static bool start_tof(VL53L0X& s, uint8_t xshut, uint8_t address) {
    digitalWrite(xshut, HIGH);
    delay(10);
    s.setTimeout(50);
    if (!s.init()) return false;
    s.setAddress(address);
    s.setMeasurementTimingBudget(kTofBudgetUs);
    s.startContinuous();
    return true;
  }

  // A new range when the sensor says one is ready (its interrupt status), without
  // waiting: readRangeContinuousMillimeters returns at once then.
  static void poll_tof(VL53L0X& s, bool ok, qf::fw::RangeReading* out, bool* fresh) {
    if (!ok) {
      out->responding = false;
      out->status = qf::proto::kHardwareFail;
      *fresh = true;
      return;
    }
    if ((s.readReg(VL53L0X::RESULT_INTERRUPT_STATUS) & 0x07) == 0) return;
    const uint16_t mm = s.readRangeContinuousMillimeters();
    out->responding = !s.timeoutOccurred();
    if (!out->responding) {
      out->status = qf::proto::kHardwareFail;
    } else if (mm >= 8190) {  // the library's "out of range"
      out->status = qf::proto::kPhaseFail;
    } else {
      out->status = qf::proto::kRangeValid;
    }
    out->mm = mm;
    *fresh = true;
  }

  Adafruit_BNO055 bno_{55, 0x28, &Wire};
  VL53L0X front_, left_;
  bool imu_ok_ = false, front_ok_ = false, left_ok_ = false;
  qf::fw::RangeReading front_reading_, left_reading_;
  bool front_new_ = false, left_new_ = false;
  uint32_t last_imu_us_ = 0;
  uint32_t boot_us_ = 0;
};

TeensyHardware hardware;
qf::fw::Config config;  // defaults: 100 ms watchdog, the default thrust curve
qf::fw::Firmware firmware(hardware, config);

}  // namespace

void setup() {
  Serial.begin(115200);  // USB: the rate is ignored
  hardware.begin();
  firmware.begin();
}

void loop() { firmware.loop(); }
