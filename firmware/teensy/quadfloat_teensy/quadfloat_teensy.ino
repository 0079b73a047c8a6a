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
// Libraries (Arduino library manager): "Adafruit BNO055" (its register map only: its
// begin() can wait forever for the chip id and its reads ignore I2C errors, so the
// BNO055 is started and read here with Wire, every result checked), "VL53L0X" by Pololu.
// Build: see ../README.md (Teensyduino or arduino-cli with --library ../protocol
// --library ../core).
//
// Cross-compiled in CI (make firmware: the pinned Teensy core, -Wall -Wextra -Werror),
// NOT RUN on a Teensy yet (no hardware here). Pins, the divider and the I2C wiring below
// are assumptions to check against the vehicle (../README.md, bring-up).
#include <Adafruit_BNO055.h>
#include <VL53L0X.h>
#include <Wire.h>
#include <avr/eeprom.h>  // E2END

#include "firmware.hpp"

namespace {

using qf::fw::SensorId;
namespace proto = qf::proto;

// ---- wiring (check against the vehicle) ---------------------------------------------
// motor_1 .. motor_4: pin 2 is FTM3 channel 0, pins 3 and 4 FTM1 channels 0 and 1, pin 5
// FTM0 channel 7 on the Teensy 3.6 (cores/teensy3/pins_teensy.c); the fault handler
// writes those channel registers directly (EscChannel below): change both together.
constexpr uint8_t kEscPins[4] = {2, 3, 4, 5};
constexpr uint8_t kXshut[2] = {6, 7};           // VL53L0X front, left XSHUT
constexpr uint8_t kTofAddr[2] = {0x30, 0x31};   // assigned at each start (0x29 from reset)
constexpr uint8_t kBnoAddr = 0x28;              // BNO055 with COM3 low
constexpr uint32_t kImuPeriodUs = 10000;        // 100 Hz (BNO055 fusion output rate)
constexpr uint32_t kTofBudgetUs = 30000;        // 33 Hz ranging
constexpr uint16_t kTofIoTimeoutMs = 20;        // the Pololu library's waits inside init()
constexpr uint32_t kTofPollUs = 2000;           // look at the "ready" bit every 2 ms
constexpr uint32_t kEscFrequencyHz = 400;
constexpr uint32_t kPwmBits = 16;
constexpr uint8_t kLedPin = LED_BUILTIN;        // 13: the status LED (core/led.hpp)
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

// ---- H2: I2C with every Wire result kept (SensorCause 1..4 are Wire's codes) ----------
uint8_t i2c_write(uint8_t addr, const uint8_t* data, size_t n) {
  Wire.beginTransmission(addr);
  Wire.write(data, n);
  return Wire.endTransmission();  // 0 ok, 1 too long, 2 address NACK, 3 data NACK, 4 bus
}
uint8_t i2c_write_reg(uint8_t addr, uint8_t reg, uint8_t value) {
  const uint8_t b[2] = {reg, value};
  return i2c_write(addr, b, 2);
}
uint8_t i2c_read(uint8_t addr, uint8_t reg, uint8_t* out, uint8_t n) {
  Wire.beginTransmission(addr);
  Wire.write(reg);
  const uint8_t e = Wire.endTransmission(false);  // repeated start
  if (e != 0) return e;
  if (Wire.requestFrom(addr, n) != n) return proto::kCauseI2cShortRead;
  for (uint8_t i = 0; i < n; ++i) out[i] = static_cast<uint8_t>(Wire.read());
  return 0;
}
int16_t le16(const uint8_t* p) { return static_cast<int16_t>(p[0] | (p[1] << 8)); }

uint8_t bno_mode(uint8_t fusion) {
  return fusion == proto::kFusionImuPlus ? OPERATION_MODE_IMUPLUS : OPERATION_MODE_NDOF;
}
// ---- end H2 ----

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

    // ---- H2: the bus and the VL53L0X resets; the sensors start in the loop ----
    for (uint8_t pin : kXshut) {
      pinMode(pin, OUTPUT);
      digitalWrite(pin, LOW);  // both in reset: both answer at 0x29 when raised
    }
    Wire.begin();
    f_100k_ = I2C0_F;  // the divider Wire.begin() sets (100 kHz)
    Wire.setClock(400000);
    f_400k_ = I2C0_F;
    pinMode(kLedPin, OUTPUT);
    digitalWrite(kLedPin, HIGH);  // on from reset until the loop runs
    // ---- end H2 ----
  }

  uint32_t micros() override { return ::micros(); }

  // ---- H2: sensors: only Wire and library results mapped here; the rules are in
  // core/sensors.cpp ----
  bool read_imu(qf::fw::ImuReading* out, bool* ok) override {
    const uint32_t now = ::micros();
    if (static_cast<uint32_t>(now - last_imu_us_) < kImuPeriodUs) return false;
    last_imu_us_ += kImuPeriodUs;
    if (static_cast<uint32_t>(now - last_imu_us_) > kImuPeriodUs) last_imu_us_ = now;
    // The registers as they are (the wire's units): accel, gyro, quaternion, CALIB_STAT.
    uint8_t acc[6], gyr[6], quat[8], cal = 0;
    uint8_t e = i2c_read(kBnoAddr, Adafruit_BNO055::BNO055_ACCEL_DATA_X_LSB_ADDR, acc, 6);
    if (e == 0) e = i2c_read(kBnoAddr, Adafruit_BNO055::BNO055_GYRO_DATA_X_LSB_ADDR, gyr, 6);
    if (e == 0) {
      e = i2c_read(kBnoAddr, Adafruit_BNO055::BNO055_QUATERNION_DATA_W_LSB_ADDR, quat, 8);
    }
    if (e == 0) e = i2c_read(kBnoAddr, Adafruit_BNO055::BNO055_CALIB_STAT_ADDR, &cal, 1);
    *ok = e == 0;
    out->cause = e;
    if (e != 0) return true;
    for (int i = 0; i < 4; ++i) out->quat_wxyz[i] = le16(quat + 2 * i);
    for (int i = 0; i < 3; ++i) {
      out->gyro[i] = le16(gyr + 2 * i);
      out->accel[i] = le16(acc + 2 * i);
    }
    out->calibration = cal;
    return true;
  }

  bool read_range(SensorId id, qf::fw::RangeReading* out) override {
    const int k = id == SensorId::kTofFront ? 0 : 1;
    VL53L0X& s = tof_[k];
    const uint32_t now = ::micros();
    if (static_cast<uint32_t>(now - next_poll_us_[k]) > 0x7FFFFFFFu) return false;
    next_poll_us_[k] = now + kTofPollUs;
    const uint8_t ready = s.readReg(VL53L0X::RESULT_INTERRUPT_STATUS);
    if (s.last_status != 0) {
      out->responding = false;
      out->cause = s.last_status;
      return true;
    }
    if ((ready & 0x07) == 0) return false;
    // A sensor that does not answer reads 0xFF here ("ready") and 0xFFFF below: the
    // core takes 0xFFFF as no measurement.
    const uint16_t mm = s.readRangeContinuousMillimeters();
    if (s.timeoutOccurred()) {
      out->responding = false;
      out->cause = proto::kCauseRangeTimeout;
    } else if (s.last_status != 0) {
      out->responding = false;
      out->cause = s.last_status;
    }
    out->mm = mm;
    out->status = mm >= 8190 ? proto::kPhaseFail : proto::kRangeValid;  // 8190: out of range
    return true;
  }

  qf::fw::StartStep sensor_start(SensorId id, uint8_t step,
                                 const qf::fw::StartArgs& args) override {
    if (id == SensorId::kImu) return bno_step(step, args);
    const int k = id == SensorId::kTofFront ? 0 : 1;
    qf::fw::StartStep r;
    switch (step) {
      case 0:
        digitalWrite(kXshut[k], LOW);  // reset: it comes back at 0x29
        r.wait_us = 2000;
        return r;
      case 1:
        digitalWrite(kXshut[k], HIGH);  // boots in 1.2 ms (datasheet tBOOT)
        r.wait_us = 2000;
        return r;
      default: {
        VL53L0X& s = tof_[k];
        s = VL53L0X();  // the library's idea of its address back to 0x29, as the sensor's
        s.setTimeout(kTofIoTimeoutMs);
        if (!s.init()) {
          r.cause = s.last_status != 0 ? s.last_status : static_cast<uint8_t>(proto::kCauseInitFailed);
          return r;  // the core puts it back in reset (XSHUT low)
        }
        s.setAddress(kTofAddr[k]);
        if (s.last_status != 0 || s.readReg(VL53L0X::IDENTIFICATION_MODEL_ID) != 0xEE) {
          r.cause = s.last_status != 0 ? s.last_status : static_cast<uint8_t>(proto::kCauseChipId);
          return r;
        }
        if (!s.setMeasurementTimingBudget(kTofBudgetUs)) {
          r.cause = proto::kCauseInitFailed;
          return r;
        }
        s.startContinuous();
        if (s.last_status != 0) {
          r.cause = s.last_status;
          return r;
        }
        next_poll_us_[k] = ::micros();
        r.done = true;
        return r;
      }
    }
  }

  void sensor_off(SensorId id) override {
    if (id != SensorId::kImu) digitalWrite(kXshut[id == SensorId::kTofFront ? 0 : 1], LOW);
  }

  void i2c_set_clock(uint32_t hz) override { Wire.setClock(hz); }
  uint32_t i2c_clock_hz() override {
    // What the I2C0 divider says, so a Wire.begin() elsewhere (100 kHz) is seen.
    if (I2C0_F == f_400k_) return 400000;
    return I2C0_F == f_100k_ ? 100000 : 0;
  }

  bool imu_read_offsets(qf::fw::ImuOffsets* out) override {
    // Offsets are readable in CONFIG mode only (datasheet 3.6.4): 19 ms to enter it,
    // 7 ms back to fusion.
    if (i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_OPR_MODE_ADDR,
                      OPERATION_MODE_CONFIG) != 0) {
      return false;
    }
    delay(20);
    const uint8_t e = i2c_read(kBnoAddr, Adafruit_BNO055::ACCEL_OFFSET_X_LSB_ADDR, out->bytes,
                               qf::fw::kImuOffsetBytes);
    const uint8_t back = i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_OPR_MODE_ADDR,
                                       bno_mode(fusion_));
    delay(8);
    return e == 0 && back == 0;
  }

  bool eeprom_read(uint32_t addr, uint8_t* buf, size_t n) override {
    if (addr + n > E2END + 1) return false;
    eeprom_read_block(buf, reinterpret_cast<const void*>(addr), n);
    return true;
  }
  bool eeprom_write(uint32_t addr, const uint8_t* buf, size_t n) override {
    if (addr + n > E2END + 1) return false;
    eeprom_write_block(buf, reinterpret_cast<void*>(addr), n);
    return true;
  }
  void status_led(bool on) override { digitalWrite(kLedPin, on ? HIGH : LOW); }
  // ---- end H2 ----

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
  // ---- H2: the BNO055's start, in steps with no wait inside (the core schedules them) --
  qf::fw::StartStep bno_step(uint8_t step, const qf::fw::StartArgs& args) {
    qf::fw::StartStep r;
    uint8_t e = 0;
    switch (step) {
      case 0:  // Wire.begin() (also clears a bus a failed transfer left busy): 100 kHz,
               // the core sets the clock again; then as case 2
        Wire.begin();
        // fall through
      case 2: {  // CHIP_ID until it answers (power-on or reset boot: 650 ms)
        uint8_t id = 0;
        e = i2c_read(kBnoAddr, Adafruit_BNO055::BNO055_CHIP_ID_ADDR, &id, 1);
        if (e == proto::kCauseI2cAddressNack) {  // still booting: poll again
          r.again = true;
          r.wait_us = 10000;
        } else if (e != 0) {
          r.cause = e;
        } else if (id != BNO055_ID) {
          r.cause = proto::kCauseChipId;
        }
        return r;
      }
      case 1:  // CONFIG mode, then a reset (SYS_TRIGGER RST_SYS)
        e = i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_OPR_MODE_ADDR, OPERATION_MODE_CONFIG);
        if (e == 0) e = i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_SYS_TRIGGER_ADDR, 0x20);
        r.cause = e;
        r.wait_us = 20000;
        return r;
      case 3:  // normal power, register page 0, external crystal (CLK_SEL)
        e = i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_PWR_MODE_ADDR,
                          Adafruit_BNO055::POWER_MODE_NORMAL);
        if (e == 0) e = i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_PAGE_ID_ADDR, 0);
        if (e == 0) e = i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_SYS_TRIGGER_ADDR, 0x80);
        r.cause = e;
        r.wait_us = 10000;
        return r;
      case 4: {  // the stored offsets (one burst, still in CONFIG), then the fusion mode
        if (args.offsets != nullptr) {
          uint8_t b[1 + qf::fw::kImuOffsetBytes];
          b[0] = Adafruit_BNO055::ACCEL_OFFSET_X_LSB_ADDR;
          memcpy(b + 1, args.offsets->bytes, qf::fw::kImuOffsetBytes);
          e = i2c_write(kBnoAddr, b, sizeof b);
        }
        fusion_ = args.fusion;
        if (e == 0) {
          e = i2c_write_reg(kBnoAddr, Adafruit_BNO055::BNO055_OPR_MODE_ADDR, bno_mode(fusion_));
        }
        r.cause = e;
        r.wait_us = 20000;  // config -> fusion: 7 ms, and the first fused output
        return r;
      }
      default:
        last_imu_us_ = ::micros();
        r.done = true;
        return r;
    }
  }
  // ---- end H2 ----

  VL53L0X tof_[2];
  uint32_t next_poll_us_[2] = {0, 0};
  uint8_t fusion_ = proto::kFusionNdof;
  uint8_t f_100k_ = 0, f_400k_ = 0;
  uint32_t last_imu_us_ = 0;
  uint8_t reset_cause_ = qf::proto::kResetUnknown;
};

TeensyHardware hardware;
qf::fw::Config config;  // defaults: 100 ms watchdog, the default thrust curve, NDOF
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
  hardware.begin();      // pins and the bus only: no sensor is waited for here
  firmware.begin();
  watchdog_configure(kWatchdogMs);
}

void loop() { firmware.loop(); }
