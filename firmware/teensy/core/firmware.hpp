// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The Teensy's logic behind a small hardware interface: the handshake, sensor frames,
// the command watchdog, latched arming, ESC readiness from the battery voltage, the
// transmit queue and the thrust curve (docs/teensy_protocol.md). Plain
// C++17, no Arduino, no heap: the sketch (quadfloat_teensy/) implements Hardware with
// the BNO055, VL53L0X and ESC drivers; host/teensy_host.cpp implements it with a pty and
// simulated sensors, so the same Firmware runs against the Python bridge in the tests.
#pragma once

#include <cstddef>
#include <cstdint>

#include "protocol.hpp"
#include "bringup.hpp"  // H2: motor test, ESC calibration
#include "led.hpp"      // H2: status LED
#include "sensors.hpp"  // H2: ImuReading, RangeReading, SensorMonitor

namespace qf {
namespace fw {

constexpr uint8_t kVersionMajor = 0;
constexpr uint8_t kVersionMinor = 2;
constexpr uint8_t kVersionPatch = 0;
// The build id in HELLO: a hash of the firmware's sources, given by the build
// (-DQF_FIRMWARE_ID=0x...u: quadfloat_ros/bridge/firmware_build.py computes it for the
// host build and the cross build alike); 0 = unknown (a build that did not set it).
#ifndef QF_FIRMWARE_ID
#define QF_FIRMWARE_ID 0u
#endif
constexpr uint32_t kFirmwareId = QF_FIRMWARE_ID;

// What the firmware needs of the board. Every call returns at once (no blocking I/O).
class Hardware {
 public:
  virtual ~Hardware() = default;
  virtual uint32_t micros() = 0;
  // A new IMU sample when one is due and read (false: none due; *ok false: the read
  // failed, out->cause says why). Only called while the BNO055 is up.
  virtual bool read_imu(ImuReading* out, bool* ok) = 0;
  // ---- H2: sensor health hooks (core/sensors.hpp). Each call is bounded by Wire's own
  // timeouts; none waits for a sensor. ----
  // A new measurement of one VL53L0X (false: none yet; out->responding false: the read
  // failed, out->cause says why). Only called while that sensor is up.
  virtual bool read_range(SensorId id, RangeReading* out) = 0;
  // One step of starting a sensor from reset (see StartStep); the default: up at once.
  virtual StartStep sensor_start(SensorId id, uint8_t step, const StartArgs& args) {
    (void)id; (void)step; (void)args;
    StartStep s;
    s.done = true;
    return s;
  }
  // Hold a sensor off (VL53L0X: XSHUT low, so it is quiet at 0x29); the BNO055: nothing.
  virtual void sensor_off(SensorId id) { (void)id; }
  // Set the I2C clock, and the clock the bus runs at now (as far as the board can tell).
  virtual void i2c_set_clock(uint32_t hz) { (void)hz; }
  virtual uint32_t i2c_clock_hz() { return 400000; }
  // The BNO055's offsets (switches it to CONFIG mode and back: ~60 ms); false: failed.
  virtual bool imu_read_offsets(ImuOffsets* out) { (void)out; return false; }
  // EEPROM (Teensy 3.6: 4096 bytes); false: not there.
  virtual bool eeprom_read(uint32_t addr, uint8_t* buf, size_t n) {
    (void)addr; (void)buf; (void)n;
    return false;
  }
  virtual bool eeprom_write(uint32_t addr, const uint8_t* buf, size_t n) {
    (void)addr; (void)buf; (void)n;
    return false;
  }
  // The status LED (core/led.hpp), called on every change.
  virtual void status_led(bool on) { (void)on; }
  // ---- end H2 ----
  // ESC pulse widths, µs (kEscStopUs = stop), motor_1 .. motor_4.
  virtual void write_esc(const uint16_t pulse_us[4]) = 0;
  // Bytes from the host (at most cap; 0 if none).
  virtual size_t serial_read(uint8_t* buf, size_t cap) = 0;

  // ---- fail-safe, battery and transmit path (H1) -------------------------------------
  // USB serial out, with Teensy 3's rules (cores/teensy3/usb_serial.c): serial_room() is
  // Serial.availableForWrite(), the room left in the current 64-byte packet (0 when no
  // packet can be had: the queue of packets for the host is full); serial_write() takes
  // at most that many bytes and never blocks; serial_send_now() hands the partial packet
  // to the USB controller now instead of after the core's 5 ms flush timer.
  virtual size_t serial_room() = 0;
  virtual void serial_write(const uint8_t* buf, size_t len) = 0;
  virtual void serial_send_now() {}
  // The hardware watchdog, fed at the end of every completed loop pass (and only there).
  virtual void watchdog_feed() {}
  // Why this boot happened (proto::ResetCause), read once from the reset controller.
  virtual uint8_t reset_cause() { return proto::kResetUnknown; }
  // The battery voltage now, mV (the ADC divider; false: no reading).
  virtual bool read_battery_mv(uint16_t* mv) { (void)mv; return false; }
  // ---- end of H1 hooks ------------------------------------------------------------------
};

// The K66's reset controller (RCM_SRS0, RCM_SRS1) -> proto::ResetCause; `fault_marker`:
// the fault handler left its mark in RAM that survives a reset (it stopped the ESCs,
// then waited for the watchdog). Power-on wins over the low-voltage bit it also sets.
uint8_t reset_cause_from_rcm(uint8_t srs0, uint8_t srs1, bool fault_marker);
constexpr uint32_t kFaultMarker = 0x51F4D00Du;   // in .noinit RAM: "the fault handler ran"

// Frames waiting for the USB packets: a byte ring, all of a frame or none of it.
class TxQueue {
 public:
  static constexpr size_t kBytes = 2048;   // ~0.5 s of telemetry at nominal rates
  bool push(const uint8_t* data, size_t len);
  // The longest contiguous run of queued bytes (0: empty) and its start.
  size_t peek(const uint8_t** data) const;
  void pop(size_t len);
  size_t size() const { return size_; }

 private:
  uint8_t buf_[kBytes];
  size_t head_ = 0, size_ = 0;
};

// ESC power and readiness from the battery voltage (the ESCs share the battery): power
// present above on_mv (and until it falls below on_mv - hysteresis_mv), ready once it has
// been present for arming_us (the ESCs' start-up tones), latched until the power goes.
// Elapsed time is a wrap-safe difference and stops being evaluated once ready, so the
// 2^32 µs wrap of micros() never makes it "not ready" again.
class EscPower {
 public:
  void update(uint16_t mv, uint32_t now, uint16_t on_mv, uint16_t hysteresis_mv,
              uint32_t arming_us);
  bool present() const { return present_; }
  bool ready() const { return ready_; }

 private:
  bool present_ = false, ready_ = false;
  uint32_t since_us_ = 0;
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
// ---- H2: the curve the host sends at the handshake (THRUST_CURVE) ----
// `m` as a curve, if it is one: (0 N, kEscStopUs) first, thrust and pulse strictly
// increasing, the last pulse <= kEscMaxUs. False (and *out untouched) otherwise.
bool curve_from_message(const proto::ThrustCurveMsg& m, ThrustCurve* out);
// ---- end H2 ----

struct Config {
  uint32_t command_timeout_us = 100000;   // watchdog: no valid command for this -> stop
  uint32_t heartbeat_period_us = 100000;  // 10 Hz
  uint32_t hello_period_us = 1000000;     // until the host's HELLO
  uint32_t arming_period_us = 100000;     // ARMING_STATE at 10 Hz and on each change
  uint32_t fault_period_us = 1000000;     // FAULT at 1 Hz and on each change
  uint32_t firmware_id = kFirmwareId;
  ThrustCurve curve = default_thrust_curve();
  // ---- fail-safe, battery and transmit path (H1) ----
  uint32_t resend_period_us = 20000;      // a changed ARMING_STATE / FAULT until acknowledged
  uint32_t battery_period_us = 100000;    // battery read and BATTERY frame at 10 Hz
  uint16_t esc_power_on_mv = 6000;        // battery above this: the ESCs have power
  uint16_t esc_power_hysteresis_mv = 500;
  uint32_t esc_arming_us = 3000000;       // ESC start-up after its power appeared
  uint32_t loop_overrun_us = 5000;        // a pass longer than this sets LOOP_OVERRUN
  uint32_t flag_hold_us = 1000000;        // TX_OVERFLOW, RX_OVERFLOW, LOOP_OVERRUN held 1 s
  size_t rx_bytes_per_pass = 256;         // host bytes decoded per pass, at most
  // The protocol-1 transmit path (a frame written at once if it fits the current USB
  // packet, else dropped; no send_now): kept only so the tests measure what it lost.
  bool tx_direct = false;
  // ---- H2: sensors and loop timing ----
  SensorTiming sensors;
  uint32_t sensor_status_period_us = 1000000;  // SENSOR_STATUS at 1 Hz and on each change
  // No arming until the host has sent a valid THRUST_CURVE (the compiled-in `curve` is
  // the model's, not the motors'): NO_THRUST_CURVE meanwhile.
  bool require_host_curve = true;
  BringupLimits bringup;            // motor test / ESC calibration guards
  // ---- end H2 ----
};

struct Counters {
  uint32_t commands_valid = 0, commands_ignored = 0, commands_clamped = 0;
  uint32_t watchdog_trips = 0, host_hellos = 0, frames_sent = 0;
  uint32_t imu_samples = 0, lidar_samples = 0;
  // ---- H1 ----
  uint32_t tx_dropped = 0;       // frames that could not be queued (counted apart from sent)
  uint32_t resends = 0;          // ARMING_STATE / FAULT sent again, not yet acknowledged
  uint32_t acks = 0;             // acknowledgements that matched an outstanding report
  uint32_t arm_refused = 0;      // armed = 1 refused (latched, ESC not ready, thrust, host)
  uint32_t loop_overruns = 0, max_pass_us = 0;
  uint32_t arming_frames = 0, fault_frames = 0;   // attempted, queued or not
  // ---- H2 ----
  uint32_t curves_accepted = 0, curves_rejected = 0, arming_refused_no_curve = 0;
  // ---- end H2 ----
};

class Firmware {
 public:
  Firmware(Hardware& hw, const Config& config);
  // Boot: stop the ESCs, say HELLO.
  void begin();
  // One pass of the main loop: serial in, sensors, watchdog, ESCs, periodic frames.
  void loop();

  bool armed() const { return armed_; }
  bool latched() const { return latched_; }
  bool esc_ready() const { return esc_power_.ready(); }
  uint32_t flags() const { return flags_; }
  const uint16_t* esc_us() const { return esc_us_; }
  const float* thrust_n() const { return thrust_n_; }
  const Counters& counters() const { return counters_; }
  const proto::DecoderStats& rx_stats() const { return decoder_.stats(); }
  const SensorMonitor& sensors() const { return sensors_; }  // H2
  bool curve_valid() const { return curve_valid_; }           // H2
  uint32_t curve_id() const { return curve_id_; }             // H2
  const ThrustCurve& curve() const { return config_.curve; }  // H2
  const Bringup& bringup() const { return bringup_; }         // H2

 private:
  // A report the host must acknowledge (ARMING_STATE, FAULT): the seqs that carried its
  // current content, re-sent until an ack names one of them.
  struct Report {
    bool pending = false;      // changed and not yet acknowledged
    bool have_seq = false;     // a frame with the current content was queued
    uint16_t first_seq = 0, last_seq = 0;
    uint32_t next_resend = 0;
    void changed() { pending = true; have_seq = false; }
    void sent(uint16_t seq);
    bool ack(uint16_t seq);
  };

  bool send(proto::Frame& frame, uint16_t* seq = nullptr);
  void drain_tx();
  void send_hello();
  void send_arming();
  void send_fault();
  void send_battery(uint16_t mv, uint32_t now);
  void on_frame(const proto::Frame& frame, uint32_t now);
  void on_ack(const proto::Ack& ack);
  void on_command(const proto::MotorCommand& cmd, uint32_t now);
  void set_armed(bool armed, uint8_t reason, uint32_t now);
  void disarm_latched(uint8_t reason, uint32_t now);
  void set_flag(uint32_t flag, bool on);
  void hold_flag(uint32_t flag, bool event, bool* held, uint32_t* since, uint32_t now);
  void apply_outputs(uint32_t now);
  // ---- H2 ----
  void poll_sensors();
  void send_sensor_status(uint32_t now);
  void on_curve(const proto::ThrustCurveMsg& m);
  // ---- end H2 ----

  Hardware& hw_;
  Config config_;
  proto::FrameDecoder decoder_;
  proto::SequenceTracker rx_seq_;
  Counters counters_;
  uint16_t tx_seq_ = 0;
  bool host_seen_ = false;       // a host HELLO with our version arrived
  bool version_ok_ = false;      // no output before a valid HELLO
  bool armed_ = false;
  bool latched_ = true;          // boot is a reset: armed = 0 first, then armed = 1 at 0 N
  uint8_t arm_reason_ = proto::kBoot;
  bool have_command_ = false;
  uint32_t last_command_us_ = 0;
  float thrust_n_[4] = {0, 0, 0, 0};      // commanded (clamped), before the curve
  uint16_t esc_us_[4] = {kEscStopUs, kEscStopUs, kEscStopUs, kEscStopUs};
  uint32_t flags_ = 0;
  uint32_t sent_flags_ = 0;
  uint32_t next_heartbeat_ = 0, next_hello_ = 0, next_arming_ = 0, next_fault_ = 0;
  // ---- H1 ----
  TxQueue txq_;
  Report arming_report_, fault_report_;
  EscPower esc_power_;
  uint16_t battery_mv_ = 0;
  uint32_t next_battery_ = 0;
  bool tx_drop_held_ = false, rx_overflow_held_ = false, overrun_held_ = false;
  uint32_t tx_drop_at_ = 0, rx_overflow_at_ = 0, overrun_at_ = 0;
  bool tx_drop_event_ = false;
  // ---- H2 ----
  SensorMonitor sensors_;
  uint32_t next_sensor_status_ = 0;
  uint32_t window_max_us_ = 0;      // longest pass since the last SENSOR_STATUS
  bool curve_valid_ = false;
  uint32_t curve_id_ = 0;
  Bringup bringup_;
  bool led_ = false;
  // ---- end H2 ----
};

}  // namespace fw
}  // namespace qf
