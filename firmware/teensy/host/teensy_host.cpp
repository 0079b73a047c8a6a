// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The Teensy firmware's logic (core/firmware.cpp) as a host program: the Teensy stand-in
// of `quadfloat teensy emulate` and of the HIL tests. The serial port is a file
// descriptor (the master side of a pty: --fd N); the sensors and the ESCs are lines on
// stdin and stdout, so the plant model (Python: quadfloat_ros/bridge/emulator.py) feeds
// it samples and reads back what the ESCs would do.
//
// What of the board is modelled, so that the tests see what the board does:
// - USB serial out as Teensy 3's core does it (cores/teensy3/usb_serial.c): 64-byte
//   packets; availableForWrite() = the room in the current packet (a new one only while
//   fewer than 8 are queued for the host); a partial packet leaves on send_now() or when
//   the 5 ms flush timer (restarted by every write) runs out; the host controller takes
//   at most --usb-packets-per-ms queued packets at each 1 ms frame start, and none while
//   the pty is full (a host that does not read NAKs). The bytes that reach the pty also go through
//   a decoder here ("the host's side of the cable"): frames per type, sequence gaps and
//   the IMU frames' latency (stamp to arrival) are in the stats.
// - The K66 watchdog (--watchdog-ms, 200): fed at the end of each completed pass; it
//   counts the time spent inside passes since the last feed (the host's waits between
//   passes are not firmware time), so only a pass that hangs trips it. A trip is a
//   reset: outputs without signal, the firmware restarted, reset cause WATCHDOG.
// - The fault handler: "fault" stops every ESC at once (the handler's register write),
//   marks RAM and halts; the watchdog then resets it, reset cause FAULT.
// - The battery divider: --battery-v (16.0) and "battery V"; the ESCs are powered above
//   the firmware's threshold and ready --esc-arming-ms (3000) after that.
//
//   stdin:  imu QW QX QY QZ GX GY GZ AX AY AZ CAL   (SI: rad/s, m/s^2; CAL the CALIB_STAT byte)
//           lidar FRONT_M FRONT_STATUS LEFT_M LEFT_STATUS
//           imu_fail                                (the BNO055 stops answering)
//           lidar_fail                              (both VL53L0X failed: a frame every pass)
//           battery VOLTS                           (the battery divider's reading)
//           hang MS                                 (the next pass hangs for MS ms)
//           fault                                   (a HardFault in the next pass)
//           reset                                   (the reset pin: sequence 0, clock near 0)
//           curve THRUST_N                          (prints the thrust curve's pulse for it)
//           stats                                   (prints the stats line now)
//           quit
//   stdout: boot T_US CAUSE                                (CAUSE: proto::ResetCause)
//           esc T_US US1 US2 US3 US4 N1 N2 N3 N4 ARMED   (on every change; 0 us: no signal)
//           curve THRUST_N PULSE_US THRUST_BACK_N
//           stats KEY=VALUE ...                          (at exit, and on "stats")
//
// Options: --fd N (required), --command-timeout-ms MS (default 100), --clock-drift-ppm D
// (the emulated crystal's error), --clock-start-us U (micros() at boot), --esc-arming-ms
// MS (3000), --battery-v V (16), --watchdog-ms MS (200), --loop-period-us U (1000: one
// pass per U), --usb-packets-per-ms N (8), --nominal-sensors (IMU at 100 Hz and ranges at
// 33 Hz from the program itself, instead of stdin), --tx-direct (protocol 1's transmit
// path, to measure what it lost).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <functional>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "firmware.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
// SIGSTOP / SIGCONT (a test freezing the Teensy) is not firmware time: the pass it
// interrupted does not count for the modelled watchdog.
volatile sig_atomic_t g_continued = 0;
void on_continue(int) { g_continued = 1; }

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

class WatchdogReset {};   // thrown out of a hung pass when the modelled watchdog fires

// ---- the Teensy 3 USB serial transmit side (H1) -----------------------------------------
class UsbTxModel {
 public:
  static constexpr size_t kPacket = 64;        // CDC_TX_SIZE
  static constexpr size_t kPacketLimit = 8;    // TX_PACKET_LIMIT
  static constexpr int kFlushMs = 5;           // TRANSMIT_FLUSH_TIMEOUT

  UsbTxModel(int fd, int packets_per_ms) : fd_(fd), per_ms_(packets_per_ms) {}

  size_t room() {
    if (!have_cur_) {
      if (queue_.size() >= kPacketLimit) return 0;
      cur_.clear();
      have_cur_ = true;
    }
    return kPacket - cur_.size();
  }
  void write(const uint8_t* buf, size_t len) {
    len = std::min(len, room());  // the firmware never asks for more
    cur_.insert(cur_.end(), buf, buf + len);
    if (cur_.size() >= kPacket) submit();
    flush_ms_ = kFlushMs;
    last_write_us_ = now_us_;
  }
  void send_now() {
    if (!have_cur_) {
      cur_.clear();
      have_cur_ = true;  // a zero-length packet, as usb_serial_flush_output() sends
    }
    submit();
    flush_ms_ = 0;
  }
  void set_time(int64_t now_us) { now_us_ = now_us; }  // the time packets are queued at
  // The USB side up to `now_ms`: each elapsed millisecond (SOF) runs the flush timer and
  // the host controller takes up to per_ms_ queued packets, at that frame boundary only
  // (conservative: a packet queued mid-frame waits for the next); `stamp_now` is micros()
  // for the latency.
  void tick(int64_t now_us, uint32_t stamp_now) {
    const int64_t now_ms = now_us / 1000;
    if (last_ms_ < 0) last_ms_ = now_ms;
    while (last_ms_ < now_ms) {
      ++last_ms_;
      budget_ = per_ms_;
      // The flush timer counts the SOFs after the last write.
      if (flush_ms_ > 0 && last_ms_ * 1000 > last_write_us_ && --flush_ms_ == 0 && have_cur_)
        submit(last_ms_ * 1000);
      // micros() at this frame boundary, for the latency of what leaves at it.
      const uint32_t stamp_at = stamp_now - static_cast<uint32_t>(now_us - last_ms_ * 1000);
      deliver(last_ms_ * 1000, stamp_at);
    }
  }
  void reset() {  // a reboot: the USB controller and its packets start again
    queue_.clear();
    queued_at_.clear();
    cur_.clear();
    have_cur_ = false;
    flush_ms_ = 0;
  }
  size_t queued() const { return queue_.size(); }

  // What reached the host, decoded (frames per type, gaps, IMU stamp -> arrival latency).
  qf::proto::FrameDecoder decoder;
  qf::proto::SequenceTracker seq;
  uint32_t packets = 0, frames = 0, by_type[256] = {};
  std::vector<uint32_t> imu_latency_us;

 private:
  void submit(int64_t at_us = -1) {
    queue_.push_back(cur_);
    queued_at_.push_back(at_us < 0 ? now_us_ : at_us);
    cur_.clear();
    have_cur_ = false;
  }
  void deliver(int64_t boundary_us, uint32_t stamp_now) {
    while (budget_ > 0 && !queue_.empty() && queued_at_.front() <= boundary_us) {
      std::vector<uint8_t>& pkt = queue_.front();
      size_t done = 0;
      while (done < pkt.size()) {
        const ssize_t n = ::write(fd_, pkt.data() + done, pkt.size() - done);
        if (n <= 0) break;
        done += static_cast<size_t>(n);
      }
      observe(pkt.data(), done, stamp_now);
      if (done < pkt.size()) {  // the pty is full: the host NAKs, the rest waits
        pkt.erase(pkt.begin(), pkt.begin() + static_cast<std::ptrdiff_t>(done));
        return;
      }
      queue_.pop_front();
      queued_at_.pop_front();
      ++packets;
      --budget_;
    }
  }
  void observe(const uint8_t* p, size_t n, uint32_t stamp_now) {
    for (size_t i = 0; i < n; ++i) {
      qf::proto::Frame f;
      qf::proto::DecodeError e;
      size_t nb;
      if (decoder.push(p[i], &f, &e, &nb) != qf::proto::FrameDecoder::Result::kFrame) continue;
      ++frames;
      ++by_type[static_cast<uint8_t>(f.type)];
      seq.observe(f.seq, f.type == qf::proto::MsgType::kHello);
      if (f.type == qf::proto::MsgType::kImu && imu_latency_us.size() < 1000000)
        imu_latency_us.push_back(stamp_now - f.imu.stamp_us);
    }
  }

  int fd_;
  int per_ms_;
  int budget_ = 0;
  std::deque<std::vector<uint8_t>> queue_;
  std::deque<int64_t> queued_at_;
  int64_t now_us_ = 0, last_write_us_ = 0;
  std::vector<uint8_t> cur_;
  bool have_cur_ = false;
  int flush_ms_ = 0;
  int64_t last_ms_ = -1;
};

struct Options {
  int fd = -1;
  double drift_ppm = 0.0;
  uint32_t start_us = 0;
  double battery_v = 16.0;
  uint32_t watchdog_us = 200000;
  uint32_t loop_period_us = 1000;
  int usb_packets_per_ms = 8;
  bool nominal_sensors = false;
};

class HostHardware : public qf::fw::Hardware {
 public:
  explicit HostHardware(const Options& o)
      : fd_(o.fd), drift_(o.drift_ppm * 1e-6), start_us_(o.start_us), usb_(o.fd, o.usb_packets_per_ms),
        battery_mv_(mv_of(o.battery_v)), watchdog_us_(o.watchdog_us), nominal_(o.nominal_sensors) {
    process_epoch_ = Clock::now();
    boot(qf::proto::kResetPowerOn);
  }
  // A reset of the MCU: clock near 0, the USB controller and the pass timers start again.
  void boot(uint8_t cause) {
    epoch_ = Clock::now();
    reset_cause_ = cause;
    usb_.reset();
    since_feed_us_ = 0;
    next_imu_us_ = 0;
    next_range_us_[0] = next_range_us_[1] = 0;
  }

  uint32_t micros() override { return raw_micros(); }
  bool read_imu(qf::fw::ImuReading* out, bool* ok) override {
    if (nominal_ && static_cast<int32_t>(raw_micros() - next_imu_us_) >= 0) {
      next_imu_us_ = raw_micros() + 10000;   // 100 Hz
      *out = qf::fw::ImuReading{};
      *ok = true;
      return true;
    }
    if (!imu_new_) return false;
    imu_new_ = false;
    *out = imu_;
    *ok = imu_ok_;
    return true;
  }
  // ---- H2: one VL53L0X at a time (core/sensors.hpp pairs them and takes a failed one
  // down; its restarts fail too while the rangers are failed) ----
  qf::fw::StartStep sensor_start(qf::fw::SensorId id, uint8_t step,
                                 const qf::fw::StartArgs& args) override {
    (void)step; (void)args;
    qf::fw::StartStep r;
    if (ranges_failed_ && id != qf::fw::SensorId::kImu) r.cause = qf::proto::kCauseI2cAddressNack;
    else r.done = true;
    return r;
  }
  bool read_range(qf::fw::SensorId id, qf::fw::RangeReading* out) override {
    const int k = id == qf::fw::SensorId::kTofFront ? 0 : 1;
    if (ranges_failed_) {
      out->responding = false;
      out->status = qf::proto::kHardwareFail;
      out->cause = qf::proto::kCauseI2cAddressNack;
      return true;
    }
    if (nominal_ && static_cast<int32_t>(raw_micros() - next_range_us_[k]) >= 0) {
      next_range_us_[k] = raw_micros() + 30000;   // 33 Hz
      out->mm = k == 0 ? 500 : 700;
      out->status = qf::proto::kRangeValid;
      return true;
    }
    if (!ranges_new_[k]) return false;
    ranges_new_[k] = false;
    *out = k == 0 ? front_ : left_;
    return true;
  }
  // ---- end H2 ----
  void write_esc(const uint16_t pulse_us[4]) override {
    for (int i = 0; i < 4; ++i) esc_[i] = pulse_us[i];
    esc_changed_ = true;
  }
  size_t serial_read(uint8_t* buf, size_t cap) override {
    if (hang_ms_ > 0 || fault_) hang_now();   // inside the pass (after its start)
    const ssize_t n = ::read(fd_, buf, cap);
    return n > 0 ? static_cast<size_t>(n) : 0;
  }
  // ---- H1: USB transmit, watchdog, reset cause, battery ----
  size_t serial_room() override { return usb_.room(); }
  void serial_write(const uint8_t* buf, size_t len) override {
    usb_.set_time(process_us());
    usb_.write(buf, len);
  }
  void serial_send_now() override {
    usb_.set_time(process_us());
    usb_.send_now();
  }
  void watchdog_feed() override { fed_ = true; }
  uint8_t reset_cause() override { return reset_cause_; }
  bool read_battery_mv(uint16_t* mv) override {
    *mv = battery_mv_;
    return true;
  }

  // The main loop's side of the watchdog: one pass of `pass_us` ended.
  bool pass_ended(uint32_t pass_us) {
    since_feed_us_ = fed_ ? 0 : since_feed_us_ + pass_us;
    fed_ = false;
    return since_feed_us_ > watchdog_us_;
  }
  void start_pass() {
    pass_start_ = Clock::now();
    fed_ = false;
  }
  int64_t process_us() const {
    return std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - process_epoch_)
        .count();
  }
  void usb_tick() {
    const int64_t now = process_us();
    usb_.tick(now, raw_micros());
  }
  UsbTxModel& usb() { return usb_; }
  std::function<void()> on_esc_now;   // prints an ESC change at once (the fault handler's)

  void set_imu(const qf::fw::ImuReading& r, bool ok) { imu_ = r; imu_ok_ = ok; imu_new_ = true; }
  void set_ranges(const qf::fw::RangeReading& f, const qf::fw::RangeReading& l) {
    front_ = f; left_ = l; ranges_new_[0] = ranges_new_[1] = true;
  }
  void fail_ranges() { ranges_failed_ = true; }
  void set_battery(double volts) { battery_mv_ = mv_of(volts); }
  void hang(double ms) { hang_ms_ = ms; }
  void fault() { fault_ = true; }
  bool fault_marker() const { return fault_marker_; }
  void clear_fault_marker() { fault_marker_ = false; }
  bool take_esc_change(uint16_t out[4]) {
    if (!esc_changed_) return false;
    esc_changed_ = false;
    for (int i = 0; i < 4; ++i) out[i] = esc_[i];
    return true;
  }
  void no_signal() { for (uint16_t& e : esc_) e = 0; esc_changed_ = true; }
  uint32_t raw_micros() {
    const double us = std::chrono::duration<double, std::micro>(Clock::now() - epoch_).count();
    // A crystal slow by `drift` counts (1 - drift) µs per true µs.
    return static_cast<uint32_t>(static_cast<uint64_t>(us * (1.0 - drift_)) + start_us_);
  }

 private:
  static uint16_t mv_of(double v) {
    bool ok = true;
    return static_cast<uint16_t>(qf::proto::quantise(v, 1000.0, 0, 65535, &ok));
  }
  // A hung pass (or the fault handler's halt): spin until the modelled watchdog fires.
  void hang_now() {
    if (fault_) {
      // The fault handler: every ESC to the stop pulse straight away, the RAM mark, halt.
      for (uint16_t& e : esc_) e = qf::fw::kEscStopUs;
      esc_changed_ = true;
      fault_marker_ = true;
      if (on_esc_now) on_esc_now();
    }
    const auto until = Clock::now() + std::chrono::microseconds(
                                          static_cast<int64_t>(fault_ ? 1e12 : hang_ms_ * 1000.0));
    fault_ = false;
    hang_ms_ = 0;
    while (Clock::now() < until) {
      if (g_continued) {
        g_continued = 0;
        pass_start_ = Clock::now();
      }
      const double in_pass_us = seconds_since(pass_start_) * 1e6;
      if (since_feed_us_ + in_pass_us > watchdog_us_) throw WatchdogReset{};
      usb_tick();   // the USB controller runs on while the CPU hangs
      ::usleep(200);
    }
  }

  int fd_;
  double drift_;
  uint32_t start_us_;
  Clock::time_point epoch_, process_epoch_, pass_start_;
  UsbTxModel usb_;
  uint16_t battery_mv_;
  uint32_t watchdog_us_;
  bool nominal_;
  uint8_t reset_cause_ = qf::proto::kResetPowerOn;
  double since_feed_us_ = 0;
  bool fed_ = false;
  double hang_ms_ = 0;
  bool fault_ = false, fault_marker_ = false;
  uint32_t next_imu_us_ = 0, next_range_us_[2] = {0, 0};
  bool ranges_failed_ = false;
  qf::fw::ImuReading imu_;
  bool imu_ok_ = true, imu_new_ = false;
  qf::fw::RangeReading front_, left_;
  bool ranges_new_[2] = {false, false};
  uint16_t esc_[4] = {qf::fw::kEscStopUs, qf::fw::kEscStopUs, qf::fw::kEscStopUs,
                      qf::fw::kEscStopUs};
  bool esc_changed_ = false;
};

int16_t q(double v, double lsb) {
  bool ok = true;
  return static_cast<int16_t>(qf::proto::quantise(v, lsb, -32768, 32767, &ok));
}
uint16_t mm(double m) {
  bool ok = true;
  return static_cast<uint16_t>(qf::proto::quantise(m, qf::proto::kMmPerM, 0, 65535, &ok));
}

// One stdin line; false on quit.
bool handle_line(const std::string& line, HostHardware& hw, const qf::fw::ThrustCurve& curve,
                 bool* reset, bool* stats) {
  std::istringstream in(line);
  std::string cmd;
  in >> cmd;
  if (cmd == "imu") {
    double v[10];
    int cal = 0;
    for (double& x : v) in >> x;
    in >> cal;
    if (!in) return true;
    qf::fw::ImuReading r;
    for (int i = 0; i < 4; ++i) r.quat_wxyz[i] = q(v[i], qf::proto::kQuatLsb);
    for (int i = 0; i < 3; ++i)
      r.gyro[i] = q(v[4 + i] * qf::proto::kRadToDeg, qf::proto::kGyroLsbPerDps);
    for (int i = 0; i < 3; ++i) r.accel[i] = q(v[7 + i], qf::proto::kAccelLsbPerMps2);
    r.calibration = static_cast<uint8_t>(cal);
    hw.set_imu(r, true);
  } else if (cmd == "imu_fail") {
    hw.set_imu(qf::fw::ImuReading{}, false);
  } else if (cmd == "lidar") {
    double f = 0, l = 0;
    int fs = 0, ls = 0;
    in >> f >> fs >> l >> ls;
    if (!in) return true;
    qf::fw::RangeReading front, left;
    front.mm = mm(f);
    front.status = static_cast<uint8_t>(fs);
    left.mm = mm(l);
    left.status = static_cast<uint8_t>(ls);
    hw.set_ranges(front, left);
  } else if (cmd == "lidar_fail") {
    hw.fail_ranges();
  } else if (cmd == "battery") {
    double v = 0;
    if (in >> v) hw.set_battery(v);
  } else if (cmd == "hang") {
    double ms = 0;
    if (in >> ms) hw.hang(ms);
  } else if (cmd == "fault") {
    hw.fault();
  } else if (cmd == "curve") {
    std::string text;
    in >> text;
    const float t = std::strtof(text.c_str(), nullptr);  // also "nan", "inf"
    const uint16_t pulse = curve.pulse_for(t);
    std::printf("curve %s %u %.6f\n", text.c_str(), pulse, curve.thrust_for(pulse));
  } else if (cmd == "reset") {
    *reset = true;
  } else if (cmd == "stats") {
    *stats = true;
  } else if (cmd == "quit") {
    return false;
  }
  return true;
}

uint32_t percentile(std::vector<uint32_t> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
  return v[std::min(k, v.size() - 1)];
}

void print_stats(const qf::fw::Firmware& fw, HostHardware& hw, uint32_t boots) {
  const qf::fw::Counters& c = fw.counters();
  const qf::proto::DecoderStats& s = fw.rx_stats();
  UsbTxModel& u = hw.usb();
  using T = qf::proto::MsgType;
  auto n = [&](T t) { return u.by_type[static_cast<uint8_t>(t)]; };
  std::printf(
      "stats boots=%u commands_valid=%u commands_ignored=%u commands_clamped=%u "
      "watchdog_trips=%u host_hellos=%u frames_sent=%u imu_samples=%u lidar_samples=%u "
      "rx_frames=%u rx_crc_errors=%u rx_resyncs=%u tx_dropped=%u resends=%u acks=%u "
      "arm_refused=%u arming_frames=%u fault_frames=%u loop_overruns=%u max_pass_us=%u flags=%u armed=%d latched=%d "
      "esc_ready=%d reset_cause=%u usb_packets=%u usb_frames=%u usb_lost=%u usb_hello=%u "
      "usb_heartbeat=%u usb_imu=%u usb_lidar=%u usb_arming=%u usb_fault=%u usb_battery=%u "
      "imu_latency_p50_us=%u imu_latency_p99_us=%u imu_latency_max_us=%u",
      boots, c.commands_valid, c.commands_ignored, c.commands_clamped, c.watchdog_trips,
      c.host_hellos, c.frames_sent, c.imu_samples, c.lidar_samples, s.frames, s.crc_errors,
      s.resyncs, c.tx_dropped, c.resends, c.acks, c.arm_refused, c.arming_frames, c.fault_frames, c.loop_overruns,
      c.max_pass_us, fw.flags(), fw.armed() ? 1 : 0, fw.latched() ? 1 : 0,
      fw.esc_ready() ? 1 : 0, hw.reset_cause(), u.packets, u.frames, u.seq.lost(),
      n(T::kHello), n(T::kHeartbeat), n(T::kImu), n(T::kLidar), n(T::kArmingState),
      n(T::kFault), n(T::kBattery), percentile(u.imu_latency_us, 0.5),
      percentile(u.imu_latency_us, 0.99), percentile(u.imu_latency_us, 1.0));
  // H2: the host's thrust curve
  std::printf(" curve_valid=%d curves_accepted=%u curves_rejected=%u "
              "arming_refused_no_curve=%u\n",
              fw.curve_valid() ? 1 : 0, c.curves_accepted, c.curves_rejected,
              c.arming_refused_no_curve);
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  qf::fw::Config config;
  // H2: the plant's lidar lines come at its pace, which a loaded test host can stretch:
  // no "silent VL53L0X" timeout here (host/board_model.cpp tests it).
  config.sensors.range_stale_us = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string key = argv[i];
    const bool has_value = i + 1 < argc;
    auto value = [&]() { return std::string(argv[++i]); };
    if (key == "--nominal-sensors") opt.nominal_sensors = true;
    else if (key == "--tx-direct") config.tx_direct = true;
    else if (!has_value) {
      std::fprintf(stderr, "teensy_host: %s needs a value\n", key.c_str());
      return 2;
    } else if (key == "--fd") opt.fd = std::atoi(value().c_str());
    else if (key == "--command-timeout-ms")
      config.command_timeout_us = static_cast<uint32_t>(std::atof(value().c_str()) * 1000.0);
    else if (key == "--clock-drift-ppm") opt.drift_ppm = std::atof(value().c_str());
    else if (key == "--clock-start-us")
      opt.start_us = static_cast<uint32_t>(std::strtoul(value().c_str(), nullptr, 10));
    else if (key == "--esc-arming-ms")
      config.esc_arming_us = static_cast<uint32_t>(std::atof(value().c_str()) * 1000.0);
    else if (key == "--battery-v") opt.battery_v = std::atof(value().c_str());
    else if (key == "--watchdog-ms")
      opt.watchdog_us = static_cast<uint32_t>(std::atof(value().c_str()) * 1000.0);
    else if (key == "--loop-period-us")
      opt.loop_period_us = static_cast<uint32_t>(std::strtoul(value().c_str(), nullptr, 10));
    else if (key == "--usb-packets-per-ms") opt.usb_packets_per_ms = std::atoi(value().c_str());
    else {
      std::fprintf(stderr, "teensy_host: unknown option %s\n", key.c_str());
      return 2;
    }
  }
  if (opt.fd < 0) {
    std::fprintf(stderr, "teensy_host: --fd N (the serial port's file descriptor) is required\n");
    return 2;
  }
  fcntl(opt.fd, F_SETFL, fcntl(opt.fd, F_GETFL) | O_NONBLOCK);
  fcntl(0, F_SETFL, fcntl(0, F_GETFL) | O_NONBLOCK);
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  signal(SIGPIPE, SIG_IGN);
  signal(SIGCONT, on_continue);

  HostHardware hw(opt);
  alignas(qf::fw::Firmware) unsigned char storage[sizeof(qf::fw::Firmware)];
  auto* fw = new (storage) qf::fw::Firmware(hw, config);
  fw->begin();
  std::printf("boot %u %u\n", hw.raw_micros(), hw.reset_cause());
  std::fflush(stdout);
  std::string pending;
  uint32_t boots = 1;
  bool running = true;
  auto next_pass = Clock::now();
  auto print_esc = [&]() {
    uint16_t esc[4];
    if (hw.take_esc_change(esc)) {
      std::printf("esc %u %u %u %u %u %.6f %.6f %.6f %.6f %d\n", hw.raw_micros(), esc[0], esc[1],
                  esc[2], esc[3], fw->curve().thrust_for(esc[0]),  // H2: the host's curve
                  fw->curve().thrust_for(esc[1]), fw->curve().thrust_for(esc[2]),
                  fw->curve().thrust_for(esc[3]), fw->armed() ? 1 : 0);
    }
  };
  hw.on_esc_now = [&]() {
    print_esc();
    std::fflush(stdout);
  };
  auto reboot = [&](uint8_t cause) {
    // The reset: the ESC pins float (no pulses) until the new boot drives the stop pulse.
    hw.no_signal();
    print_esc();
    fw->~Firmware();
    hw.boot(cause);
    fw = new (storage) qf::fw::Firmware(hw, config);
    fw->begin();
    ++boots;
    std::printf("boot %u %u\n", hw.raw_micros(), hw.reset_cause());
  };
  while (running && !g_stop) {
    // One pass every loop_period_us; the pty and stdin are read meanwhile.
    next_pass += std::chrono::microseconds(opt.loop_period_us);
    const auto now = Clock::now();
    if (next_pass < now) next_pass = now;
    const auto wait = std::chrono::duration_cast<std::chrono::nanoseconds>(next_pass - now);
    timespec ts{static_cast<time_t>(wait.count() / 1000000000), static_cast<long>(wait.count() % 1000000000)};
    pollfd fds[1] = {{0, POLLIN, 0}};
    ppoll(fds, 1, &ts, nullptr);
    char buf[4096];
    ssize_t n;
    bool reset = false, stats = false;
    while ((n = ::read(0, buf, sizeof(buf))) > 0) pending.append(buf, static_cast<size_t>(n));
    if (n == 0) running = false;  // the plant side went away
    size_t nl;
    while ((nl = pending.find('\n')) != std::string::npos) {
      if (!handle_line(pending.substr(0, nl), hw, fw->curve(), &reset, &stats)) running = false;  // H2
      pending.erase(0, nl + 1);
    }
    if (reset) reboot(qf::proto::kResetPin);
    hw.start_pass();
    const auto t0 = Clock::now();
    bool tripped = false;
    try {
      fw->loop();
    } catch (const WatchdogReset&) {
      tripped = true;
    }
    print_esc();  // also the fault handler's direct stop
    auto pass_us = std::chrono::duration_cast<std::chrono::microseconds>(Clock::now() - t0).count();
    if (g_continued) {  // stopped and continued during the pass: not a hang
      g_continued = 0;
      pass_us = 0;
    }
    if (tripped || hw.pass_ended(static_cast<uint32_t>(pass_us))) {
      const uint8_t srs0 = 0x20;  // RCM_SRS0_WDOG
      reboot(qf::fw::reset_cause_from_rcm(srs0, 0, hw.fault_marker()));
      hw.clear_fault_marker();
    }
    hw.usb_tick();
    if (stats) print_stats(*fw, hw, boots);
    std::fflush(stdout);
  }
  print_stats(*fw, hw, boots);
  std::fflush(stdout);
  fw->~Firmware();
  return 0;
}
