// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// Quad-float Teensy 3.6 firmware: the hardware side of qf::fw::Firmware
// (../core/firmware.hpp). Everything the bridge talks to (handshake, frames, the command
// watchdog, arming, the thrust curve) is in ../core and ../protocol, plain C++ that the
// tests build and run on the host; this file is only the board: the BNO055 (I2C, NDOF
// fusion), the two VL53L0X (I2C, addresses set through their XSHUT pins), the four ESC
// outputs (400 Hz PWM, 1000..2000 us), USB serial (a byte queue drained into the free
// USB packets, one send_now() a pass), the battery divider, the K66 watchdog, the fault
// handler and the reset cause.
//
// Libraries (Arduino library manager): "Adafruit BNO055" (and its dependency "Adafruit
// Unified Sensor"), "VL53L0X" by Pololu. Build: see ../README.md (Teensyduino or
// arduino-cli with --library ../protocol --library ../core).
//
// Cross-compiled in CI (make firmware: the pinned Teensy core, -Wall -Wextra -Werror),
// NOT RUN on a Teensy yet (no hardware here). Pins, the divider and the I2C wiring below
// are assumptions to check against the vehicle (../README.md, bring-up).
#include <Adafruit_BNO055.h>
#include <VL53L0X.h>
#include <Wire.h>

#include "firmware.hpp"

namespace {

// ---- wiring (check against the vehicle) ---------------------------------------------
// motor_1 .. motor_4: pin 2 is FTM3 channel 0, pins 3 and 4 FTM1 channels 0 and 1, pin 5
// FTM0 channel 7 on the Teensy 3.6 (cores/teensy3/pins_teensy.c); the fault handler
// writes those channel registers directly (EscChannel below): change both together.
constexpr uint8_t kEscPins[4] = {2, 3, 4, 5};
constexpr uint8_t kXshutFront = 6;              // VL53L0X front XSHUT
constexpr uint8_t kXshutLeft = 7;               // VL53L0X left XSHUT
constexpr uint8_t kAddrFront = 0x30;            // assigned at boot (default 0x29)
constexpr uint8_t kAddrLeft = 0x31;
constexpr uint32_t kImuPeriodUs = 10000;        // 100 Hz (BNO055 fusion output rate)
constexpr uint32_t kTofBudgetUs = 30000;        // 33 Hz ranging
constexpr uint32_t kEscFrequencyHz = 400;
constexpr uint32_t kPwmBits = 16;
// ---- H1: battery divider, watchdog -------------------------------------------------
// Battery voltage: a divider from the battery's + (the ESCs' supply) to kBatteryPin,
// 10 kOhm over 2.2 kOhm to ground (4S full, 16.8 V -> 3.03 V; keep it under 3.3 V), and
// 100 nF across the 2.2 kOhm. Vbat = ADC volts * kBatteryDivider.
constexpr uint8_t kBatteryPin = A9;             // pin 23
constexpr float kBatteryDivider = (10.0f + 2.2f) / 2.2f;
constexpr float kAdcRefV = 3.3f;
constexpr uint32_t kAdcBits = 12;
// The K66 watchdog (its 1 kHz LPO clock, +-a few %): 4 s from reset until setup() is
// done (the core's USB start alone waits 300 ms; everything setup() waits for must fit
// in the rest, or it resets, reason WATCHDOG), then 200 ms, fed at the end of each
// completed loop pass (qf::fw::Firmware::loop -> watchdog_feed).
constexpr uint16_t kWatchdogBootMs = 4000;
constexpr uint16_t kWatchdogMs = 200;

// The ESC channels as the fault handler writes them: channel value and modulo registers.
struct EscChannel {
  volatile uint32_t* cv;
  volatile uint32_t* mod;
};
static_assert(kEscPins[0] == 2 && kEscPins[1] == 3 && kEscPins[2] == 4 && kEscPins[3] == 5,
              "the fault handler's ESC channels are those of pins 2, 3, 4, 5");

// Survives a reset (.noinit: not zeroed by the startup code): the fault handler ran.
__attribute__((section(".noinit"))) volatile uint32_t g_fault_marker;

// Every ESC to the stop pulse at once, by register (no library call: it runs in a fault).
void stop_escs_now() {
  const EscChannel ch[4] = {{&FTM3_C0V, &FTM3_MOD}, {&FTM1_C0V, &FTM1_MOD},
                            {&FTM1_C1V, &FTM1_MOD}, {&FTM0_C7V, &FTM0_MOD}};
  const uint32_t period_us = 1000000 / kEscFrequencyHz;
  for (const EscChannel& c : ch) *c.cv = (*c.mod + 1) * qf::fw::kEscStopUs / period_us;
}

[[noreturn]] void fault_halt() {
  __disable_irq();  // nothing else runs (nothing rewrites the ESC channels)
  stop_escs_now();
  g_fault_marker = qf::fw::kFaultMarker;
  for (;;) {
    __asm__ volatile("nop");  // not fed: the watchdog resets the board within 200 ms
  }
}

void watchdog_configure(uint16_t timeout_ms) {
  noInterrupts();
  WDOG_UNLOCK = WDOG_UNLOCK_SEQ1;
  WDOG_UNLOCK = WDOG_UNLOCK_SEQ2;
  __asm__ volatile("nop");
  __asm__ volatile("nop");
  WDOG_TOVALH = 0;
  WDOG_TOVALL = timeout_ms;   // LPO, 1 kHz: one count a millisecond
  WDOG_PRESC = 0;
  WDOG_STCTRLH = WDOG_STCTRLH_ALLOWUPDATE | WDOG_STCTRLH_WDOGEN | WDOG_STCTRLH_WAITEN |
                 WDOG_STCTRLH_STOPEN;
  interrupts();
}

class TeensyHardware : public qf::fw::Hardware {
 public:
  // Before anything else touches the board: why it reset (RCM), and the fault mark.
  void capture_reset_cause() {
    reset_cause_ = qf::fw::reset_cause_from_rcm(RCM_SRS0, RCM_SRS1,
                                                g_fault_marker == qf::fw::kFaultMarker);
    g_fault_marker = 0;
  }

  void begin() {
    for (uint8_t pin : kEscPins) {
      analogWriteFrequency(pin, kEscFrequencyHz);
    }
    analogWriteResolution(kPwmBits);
    const uint16_t stop[4] = {qf::fw::kEscStopUs, qf::fw::kEscStopUs, qf::fw::kEscStopUs,
                              qf::fw::kEscStopUs};
    write_esc(stop);
    analogReadResolution(kAdcBits);
    analogReadAveraging(16);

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

  size_t serial_read(uint8_t* buf, size_t cap) override {
    const int n = Serial.available();
    if (n <= 0) return 0;
    return Serial.readBytes(reinterpret_cast<char*>(buf), n < static_cast<int>(cap) ? n : cap);
  }

  // ---- H1: transmit path, watchdog, reset cause, battery ----
  // At most availableForWrite() bytes: they fit the current USB packet, so write() never
  // waits (usb_serial.c); 0 when 8 packets already wait for the host.
  size_t serial_room() override {
    const int n = Serial.availableForWrite();
    return n > 0 ? static_cast<size_t>(n) : 0;
  }
  void serial_write(const uint8_t* buf, size_t len) override { Serial.write(buf, len); }
  void serial_send_now() override { Serial.send_now(); }
  void watchdog_feed() override {
    noInterrupts();  // the two refresh words within 20 bus clocks of each other
    WDOG_REFRESH = 0xA602;
    WDOG_REFRESH = 0xB480;
    interrupts();
  }
  uint8_t reset_cause() override { return reset_cause_; }
  bool read_battery_mv(uint16_t* mv) override {
    const int raw = analogRead(kBatteryPin);
    if (raw < 0) return false;
    const float volts = static_cast<float>(raw) * kAdcRefV / static_cast<float>((1u << kAdcBits) - 1) *
                        kBatteryDivider;
    *mv = static_cast<uint16_t>(lroundf(volts * 1000.0f));
    return true;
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
  uint8_t reset_cause_ = qf::proto::kResetUnknown;
};

TeensyHardware hardware;
qf::fw::Config config;  // defaults: 100 ms watchdog, the default thrust curve
qf::fw::Firmware firmware(hardware, config);

}  // namespace

// The core's startup calls this right after unlocking the watchdog (mk20dx128.c): turn
// it on instead of off, with the boot timeout.
extern "C" void startup_early_hook(void) {
  WDOG_TOVALH = 0;
  WDOG_TOVALL = kWatchdogBootMs;
  WDOG_PRESC = 0;
  WDOG_STCTRLH = WDOG_STCTRLH_ALLOWUPDATE | WDOG_STCTRLH_WDOGEN | WDOG_STCTRLH_WAITEN |
                 WDOG_STCTRLH_STOPEN;
}

// Every fault the core would otherwise spin in (fault_isr) with the ESCs still pulsing.
extern "C" void hard_fault_isr(void) { fault_halt(); }
extern "C" void memmanage_fault_isr(void) { fault_halt(); }
extern "C" void bus_fault_isr(void) { fault_halt(); }
extern "C" void usage_fault_isr(void) { fault_halt(); }

void setup() {
  hardware.capture_reset_cause();
  Serial.begin(115200);  // USB: the rate is ignored
  hardware.begin();
  firmware.begin();
  watchdog_configure(kWatchdogMs);
}

void loop() { firmware.loop(); }
