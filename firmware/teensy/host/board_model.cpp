// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The firmware (core/) on a modelled Teensy 3.6 board with a simulated clock: the I2C
// bus with Teensy Wire's rules (Wire.begin() sets 100 kHz; setClock() picks 100 or
// 400 kHz; a transaction costs its bytes at 9 clocks each; a NACK ends it after the
// address byte; a stuck bus costs Wire's 16 ms wait_idle timeout), a BNO055 (reset
// and boot time, chip id, fusion mode, offsets, CALIB_STAT) and two VL53L0X (XSHUT,
// 0x29 out of reset, address change, continuous ranging at 33 Hz, an init() costed as
// its register accesses), with faults injected on stdin. Every hook charges its
// modelled time to the clock, so the firmware's own loop-pass measurement (and its
// SENSOR_STATUS) shows what the board's would. test/test_firmware_sensors.py drives it.
//
//   stdin:  run MS                       advance the clock by MS ms, looping
//           fault DEV KIND               DEV imu|front|left; KIND ok|nack|zeros|bus|
//                                        silent|garbage|reset|initfail (see Device)
//           cal BYTE                     the BNO055's CALIB_STAT from now on
//           battery V                    the battery divider reads V (default 16; 0: no
//                                        ESC power)
//           rx HEX                       bytes from the host (frames)
//           reboot                       a new Firmware (the EEPROM is kept)
//           stats                        -> stats KEY=VALUE ...
//   stdout: tx T_US HEX                  every serial write of the firmware
//           esc T_US US1 US2 US3 US4     on every change of the ESC outputs
//
// Options: --clock-start-us U (micros() at boot), --cpu-pass-us C (modelled CPU time
// of one loop pass besides the I2C, default 10), --fusion ndof|imuplus, --i2c-hz HZ (the
// clock the firmware sets; 100000 shows the cost of the bus left at Wire's default).
//
// Modelled, not measured: the CPU time of a pass, the VL53L0X init() duration (its
// register accesses, counted from the Pololu source, plus two reference calibrations
// assumed at 5 ms each), the BNO055's boot after a reset (650 ms, datasheet table 0-2),
// the EEPROM write time.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "firmware.hpp"

namespace {

namespace proto = qf::proto;
using qf::fw::SensorId;

constexpr uint8_t kBnoAddr = 0x28, kTofBootAddr = 0x29;
constexpr uint8_t kTofAddr[2] = {0x30, 0x31};
constexpr uint32_t kWireOverheadUs = 8;        // CPU per Wire transaction (assumed)
constexpr uint32_t kStuckBusUs = 16000;        // WireKinetis wait_idle(): gives up at 16 ms
constexpr uint32_t kBnoResetUs = 650000;       // BNO055 reset -> config mode
constexpr uint32_t kBnoPeriodUs = 10000;       // 100 Hz fusion output
constexpr uint32_t kTofPeriodUs = 33000;       // 30 ms timing budget + overhead
constexpr uint32_t kTofPollUs = 2000;          // the sketch polls the ready bit every 2 ms
constexpr int kTofInitAccesses = 170;          // Pololu init(): register reads/writes
constexpr uint32_t kTofRefCalUs = 5000;        // each of its 2 reference calibrations
constexpr uint32_t kEepromByteUs = 100;

enum class Fault { kOk, kNack, kZeros, kBus, kSilent, kGarbage, kReset, kInitFail };

bool parse_fault(const std::string& s, Fault* f) {
  static const char* names[] = {"ok", "nack", "zeros", "bus", "silent", "garbage", "reset",
                                "initfail"};
  for (int i = 0; i < 8; ++i) {
    if (s == names[i]) { *f = static_cast<Fault>(i); return true; }
  }
  return false;
}

class Board : public qf::fw::Hardware {
 public:
  explicit Board(uint64_t start_us) : now_(start_us) {}

  // ---- clock and I2C ----
  uint32_t micros() override { return static_cast<uint32_t>(now_); }
  void spend(uint64_t us) { now_ += us; }
  uint64_t now() const { return now_; }
  // One transaction: start, address, `bytes` bytes, stop, at the bus clock.
  void transfer(size_t bytes) {
    const uint64_t clocks = 9 * (1 + bytes) + 2;
    spend(kWireOverheadUs + (clocks * 1000000 + hz_ - 1) / hz_);
    ++transactions_;
  }
  void wire_begin() { hz_ = 100000; }  // WireKinetis begin(): setClock(100000)
  void i2c_set_clock(uint32_t hz) override { hz_ = hz >= 400000 ? 400000 : 100000; }
  uint32_t i2c_clock_hz() override { return hz_; }

  // ---- BNO055 ----
  // An I2C access to the BNO055: false (and *code) when it fails.
  bool bno_access(size_t bytes, uint8_t* cause) {
    if (imu_fault_ == Fault::kBus) { spend(kStuckBusUs); *cause = proto::kCauseI2cBus; return false; }
    if (imu_fault_ == Fault::kNack || now_ < bno_ready_at_) {
      transfer(0);  // the address byte, NACKed
      *cause = proto::kCauseI2cAddressNack;
      return false;
    }
    transfer(bytes);
    return true;
  }
  bool read_imu(qf::fw::ImuReading* out, bool* ok) override {
    if (now_ < next_imu_) return false;
    next_imu_ += kBnoPeriodUs;
    if (next_imu_ < now_) next_imu_ = now_ + kBnoPeriodUs;
    ++imu_reads_;
    const uint64_t t0 = now_;
    // As the sketch reads it: accel, gyro, quaternion, CALIB_STAT (register, then data).
    static const size_t lengths[4] = {6, 6, 8, 1};
    for (size_t n : lengths) {
      uint8_t cause = 0;
      if (!bno_access(1, &cause) || !bno_access(n, &cause)) {
        out->cause = cause;
        *ok = false;
        last_imu_read_us_ = static_cast<uint32_t>(now_ - t0);
        return true;
      }
    }
    last_imu_read_us_ = static_cast<uint32_t>(now_ - t0);
    if (imu_fault_ == Fault::kZeros) {
      *out = qf::fw::ImuReading();
      out->quat_wxyz[0] = 0;
      *ok = true;
      return true;
    }
    *out = qf::fw::ImuReading();
    out->accel[2] = 981;
    out->calibration = calib_;
    *ok = true;
    return true;
  }

  // ---- VL53L0X ----
  struct Tof {
    bool powered = false;
    uint8_t addr = kTofBootAddr;
    bool ranging = false;
    uint64_t next_meas = 0, next_poll = 0;
    Fault fault = Fault::kOk;
  };
  int at(uint8_t addr) const {  // how many powered VL53L0X answer at addr
    int n = 0;
    for (const Tof& t : tof_) n += t.powered && t.addr == addr && t.fault != Fault::kNack;
    return n;
  }
  void sensor_off(SensorId id) override {
    if (id == SensorId::kImu) return;
    Tof& t = tof_[static_cast<int>(id) - 1];
    t.powered = false;  // XSHUT low: reset; back at 0x29 when it is raised
    t.addr = kTofBootAddr;
    t.ranging = false;
  }
  bool read_range(SensorId id, qf::fw::RangeReading* out) override {
    const int k = static_cast<int>(id) - 1;
    Tof& t = tof_[k];
    if (now_ < t.next_poll) return false;
    t.next_poll = now_ + kTofPollUs;
    const uint8_t addr = kTofAddr[k];
    if (t.fault == Fault::kBus) {
      spend(kStuckBusUs);
      out->responding = false;
      out->cause = proto::kCauseI2cBus;
      return true;
    }
    if (at(addr) == 0) {  // gone (or reset to 0x29): the address byte is NACKed
      transfer(0);
      out->responding = false;
      out->cause = proto::kCauseI2cAddressNack;
      return true;
    }
    transfer(1);
    transfer(1);  // RESULT_INTERRUPT_STATUS
    if (t.fault == Fault::kGarbage) {  // reads 0xFF: "ready", then a 0xFFFF range
      transfer(1); transfer(2); transfer(2);
      out->mm = 0xFFFF;
      out->status = proto::kPhaseFail;
      return true;
    }
    if (t.fault == Fault::kSilent || !t.ranging || now_ < t.next_meas) return false;
    transfer(1); transfer(2); transfer(2);  // the range (2 bytes), the interrupt clear
    t.next_meas += kTofPeriodUs;
    out->mm = static_cast<uint16_t>(400 + 100 * k);
    out->status = proto::kRangeValid;
    return true;
  }

  // ---- starts: the sketch's step sequences, costed ----
  qf::fw::StartStep sensor_start(SensorId id, uint8_t step,
                                 const qf::fw::StartArgs& args) override {
    qf::fw::StartStep r;
    if (id == SensorId::kImu) return bno_step(step, args);
    const int k = static_cast<int>(id) - 1;
    Tof& t = tof_[k];
    switch (step) {
      case 0:
        sensor_off(id);
        r.wait_us = 2000;
        return r;
      case 1:
        t.powered = true;  // XSHUT high: boots at 0x29 in ~1.2 ms
        r.wait_us = 2000;
        return r;
      default: {
        const int n = at(kTofBootAddr);
        if (n == 0) { transfer(0); r.cause = proto::kCauseI2cAddressNack; return r; }
        if (n > 1) {  // two answer at 0x29: their replies collide, init() fails
          ++collisions_;
          for (int i = 0; i < kTofInitAccesses / 10; ++i) transfer(2);
          r.cause = proto::kCauseInitFailed;
          return r;
        }
        for (int i = 0; i < kTofInitAccesses; ++i) transfer(2);
        spend(2 * kTofRefCalUs);
        if (t.fault == Fault::kInitFail) { r.cause = proto::kCauseInitFailed; return r; }
        transfer(2);  // setAddress
        t.addr = kTofAddr[k];
        transfer(1); transfer(1);  // model id at the new address: 0xEE
        for (int i = 0; i < 20; ++i) transfer(2);  // timing budget, startContinuous
        t.ranging = true;
        t.next_meas = now_ + kTofPeriodUs;
        r.done = true;
        return r;
      }
    }
  }
  qf::fw::StartStep bno_step(uint8_t step, const qf::fw::StartArgs& args) {
    qf::fw::StartStep r;
    uint8_t cause = 0;
    switch (step) {
      case 0:  // Wire.begin() (it also clears a stuck bus): 100 kHz; poll CHIP_ID until
               // it answers (power-on boot), the monitor's deadline bounding the polls
        wire_begin();
        // fall through
      case 2:  // the same poll after the reset
        if (!bno_access(1, &cause) || !bno_access(1, &cause)) {
          if (cause != proto::kCauseI2cAddressNack) { r.cause = cause; return r; }
          r.again = true;
          r.wait_us = 10000;
          return r;
        }
        if (imu_fault_ == Fault::kZeros) { r.cause = proto::kCauseChipId; return r; }
        return r;
      case 1:  // OPR_MODE config, SYS_TRIGGER reset
        if (!bno_access(2, &cause) || !bno_access(2, &cause)) { r.cause = cause; return r; }
        bno_ready_at_ = now_ + kBnoResetUs;
        r.wait_us = 20000;
        return r;
      case 3:  // normal power, page 0, external crystal
        for (int i = 0; i < 3; ++i) {
          if (!bno_access(2, &cause)) { r.cause = cause; return r; }
        }
        r.wait_us = 10000;
        return r;
      case 4:  // offsets (one 22-byte write), then the fusion mode
        if (args.offsets != nullptr) {
          if (!bno_access(1 + qf::fw::kImuOffsetBytes, &cause)) { r.cause = cause; return r; }
          ++offsets_written_;
        }
        if (!bno_access(2, &cause)) { r.cause = cause; return r; }
        fusion_ = args.fusion;
        r.wait_us = 20000;
        return r;
      default:
        next_imu_ = now_;
        r.done = true;
        return r;
    }
  }
  bool imu_read_offsets(qf::fw::ImuOffsets* out) override {
    uint8_t cause = 0;
    if (!bno_access(2, &cause)) return false;  // CONFIG mode
    spend(19000);
    if (!bno_access(1, &cause) || !bno_access(qf::fw::kImuOffsetBytes, &cause)) return false;
    for (size_t i = 0; i < qf::fw::kImuOffsetBytes; ++i) out->bytes[i] = static_cast<uint8_t>(i + 1);
    if (!bno_access(2, &cause)) return false;  // back to the fusion mode
    spend(7000);
    return true;
  }
  bool eeprom_read(uint32_t addr, uint8_t* buf, size_t n) override {
    if (addr + n > sizeof eeprom_) return false;
    std::memcpy(buf, eeprom_ + addr, n);
    return true;
  }
  bool eeprom_write(uint32_t addr, const uint8_t* buf, size_t n) override {
    if (addr + n > sizeof eeprom_) return false;
    std::memcpy(eeprom_ + addr, buf, n);
    spend(kEepromByteUs * n);
    ++eeprom_writes_;
    return true;
  }

  // ---- ESCs and serial ----
  void write_esc(const uint16_t pulse_us[4]) override {
    std::printf("esc %u %u %u %u %u\n", micros(), pulse_us[0], pulse_us[1], pulse_us[2],
                pulse_us[3]);
  }
  size_t serial_read(uint8_t* buf, size_t cap) override {
    size_t n = 0;
    while (n < cap && rx_pos_ < rx_.size()) buf[n++] = rx_[rx_pos_++];
    if (rx_pos_ == rx_.size()) { rx_.clear(); rx_pos_ = 0; }
    return n;
  }
  size_t serial_room() override { return 4096; }  // the host always reads here
  // The ESC power (a charged 4S battery from boot): the firmware's ESC readiness.
  bool read_battery_mv(uint16_t* mv) override {
    *mv = battery_mv_;
    return true;
  }
  void set_battery_mv(uint16_t mv) { battery_mv_ = mv; }
  uint16_t battery_mv_ = 16000;
  void serial_write(const uint8_t* buf, size_t len) override {
    std::printf("tx %u ", micros());
    for (size_t i = 0; i < len; ++i) std::printf("%02x", buf[i]);
    std::printf("\n");
  }

  void set_fault(const std::string& dev, Fault f) {
    if (dev == "imu") {
      imu_fault_ = f;
    } else {
      Tof& t = tof_[dev == "front" ? 0 : 1];
      if (f == Fault::kReset) {  // a spontaneous reset: back at 0x29, not ranging
        t.addr = kTofBootAddr;
        t.ranging = false;
        t.fault = Fault::kOk;
      } else {
        t.fault = f;
      }
    }
  }
  void push_rx(const std::vector<uint8_t>& bytes) { rx_.insert(rx_.end(), bytes.begin(), bytes.end()); }
  void set_calibration(uint8_t c) { calib_ = c; }
  void print_stats(const qf::fw::Firmware& fw) const {
    const qf::fw::Counters& c = fw.counters();
    std::printf(
        "stats t_us=%llu i2c_hz=%u imu_read_us=%u imu_reads=%u transactions=%u collisions=%u "
        "offsets_written=%u eeprom_writes=%u fusion=%u loop_max_us=%u "
        "loop_overruns=%u imu_samples=%u lidar_samples=%u flags=%u front_addr=%u "
        "left_addr=%u front_powered=%d left_powered=%d imu_state=%u front_state=%u "
        "left_state=%u\n",
        static_cast<unsigned long long>(now_), hz_, last_imu_read_us_, imu_reads_,
        transactions_, collisions_, offsets_written_, eeprom_writes_, fusion_,
        c.max_pass_us, c.loop_overruns, c.imu_samples, c.lidar_samples, fw.flags(),
        tof_[0].addr, tof_[1].addr, tof_[0].powered ? 1 : 0, tof_[1].powered ? 1 : 0,
        fw.sensors().state(SensorId::kImu), fw.sensors().state(SensorId::kTofFront),
        fw.sensors().state(SensorId::kTofLeft));
  }

 private:
  uint64_t now_;
  uint32_t hz_ = 100000;
  uint32_t transactions_ = 0, collisions_ = 0, imu_reads_ = 0, last_imu_read_us_ = 0;
  Fault imu_fault_ = Fault::kOk;
  uint64_t bno_ready_at_ = 0, next_imu_ = 0;
  uint8_t calib_ = 0;
  uint8_t fusion_ = 0;
  uint32_t offsets_written_ = 0, eeprom_writes_ = 0;
  Tof tof_[2];
  uint8_t eeprom_[4096];
  std::vector<uint8_t> rx_;
  size_t rx_pos_ = 0;

 public:
  void erase_eeprom() { std::memset(eeprom_, 0xFF, sizeof eeprom_); }
};

bool parse_hex(const std::string& hex, std::vector<uint8_t>* out) {
  if (hex.size() % 2) return false;
  for (size_t i = 0; i < hex.size(); i += 2) {
    out->push_back(static_cast<uint8_t>(std::strtol(hex.substr(i, 2).c_str(), nullptr, 16)));
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t start_us = 0;
  uint32_t cpu_pass_us = 10;
  qf::fw::Config config;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--clock-start-us") start_us = std::strtoull(argv[i + 1], nullptr, 10);
    else if (key == "--cpu-pass-us") cpu_pass_us = static_cast<uint32_t>(std::atoi(argv[i + 1]));
    else if (key == "--i2c-hz")
      config.sensors.i2c_hz = static_cast<uint32_t>(std::atoi(argv[i + 1]));
    else if (key == "--fusion")
      config.sensors.fusion = std::string(argv[i + 1]) == "imuplus" ? proto::kFusionImuPlus
                                                                     : proto::kFusionNdof;
    else {
      std::fprintf(stderr, "board_model: unknown option %s\n", key.c_str());
      return 2;
    }
  }
  Board board(start_us);
  board.erase_eeprom();
  board.wire_begin();  // the sketch's begin(): Wire.begin()
  alignas(qf::fw::Firmware) unsigned char storage[sizeof(qf::fw::Firmware)];
  auto* fw = new (storage) qf::fw::Firmware(board, config);
  fw->begin();
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string cmd;
    in >> cmd;
    if (cmd == "run") {
      double ms = 0;
      in >> ms;
      const uint64_t end = board.now() + static_cast<uint64_t>(ms * 1000.0);
      while (board.now() < end) {
        fw->loop();
        board.spend(cpu_pass_us);
      }
    } else if (cmd == "fault") {
      std::string dev, kind;
      Fault f;
      in >> dev >> kind;
      if (!parse_fault(kind, &f) || (dev != "imu" && dev != "front" && dev != "left")) {
        std::printf("error usage %s\n", line.c_str());
      } else {
        board.set_fault(dev, f);
      }
    } else if (cmd == "battery") {  // the battery divider reads V (0: no ESC power)
      double v = 0;
      in >> v;
      board.set_battery_mv(static_cast<uint16_t>(v * 1000.0));
    } else if (cmd == "cal") {
      int c = 0;
      in >> c;
      board.set_calibration(static_cast<uint8_t>(c));
    } else if (cmd == "rx") {
      std::string hex;
      in >> hex;
      std::vector<uint8_t> bytes;
      if (parse_hex(hex, &bytes)) board.push_rx(bytes);
    } else if (cmd == "reboot") {
      fw->~Firmware();
      board.wire_begin();
      fw = new (storage) qf::fw::Firmware(board, config);
      fw->begin();
    } else if (cmd == "stats") {
      board.print_stats(*fw);
    } else if (!cmd.empty()) {
      std::printf("error usage %s\n", line.c_str());
    }
    std::fflush(stdout);
  }
  fw->~Firmware();
  return 0;
}
