// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The Teensy firmware's logic (core/firmware.cpp) as a host program: the Teensy stand-in
// of `quadfloat teensy emulate` and of the HIL tests. The serial port is a file
// descriptor (the master side of a pty: --fd N); the sensors and the ESCs are lines on
// stdin and stdout, so the plant model (Python: quadfloat_ros/bridge/emulator.py) feeds
// it samples and reads back what the ESCs would do.
//
//   stdin:  imu QW QX QY QZ GX GY GZ AX AY AZ CAL   (SI: rad/s, m/s^2; CAL the CALIB_STAT byte)
//           lidar FRONT_M FRONT_STATUS LEFT_M LEFT_STATUS
//           imu_fail                                (the BNO055 stops answering)
//           reset                                   (a reboot: sequence 0, clock near 0)
//           curve THRUST_N                          (prints the thrust curve's pulse for it)
//           quit
//   stdout: boot T_US
//           esc T_US US1 US2 US3 US4 N1 N2 N3 N4 ARMED   (on every change of the outputs)
//           curve THRUST_N PULSE_US THRUST_BACK_N
//           stats KEY=VALUE ...                          (at exit)
//
// Options: --fd N (required), --command-timeout-ms MS (default 100), --clock-drift-ppm D
// (the emulated crystal's error), --clock-start-us U (micros() at boot).
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>
#include <new>
#include <string>

#include "firmware.hpp"

namespace {

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

class HostHardware : public qf::fw::Hardware {
 public:
  HostHardware(int fd, double drift_ppm, uint32_t start_us)
      : fd_(fd), drift_(drift_ppm * 1e-6), start_us_(start_us) {
    boot();
  }
  void boot() { epoch_ = std::chrono::steady_clock::now(); }

  uint32_t micros() override {
    const double us = std::chrono::duration<double, std::micro>(
                          std::chrono::steady_clock::now() - epoch_).count();
    // A crystal slow by `drift` counts (1 - drift) µs per true µs.
    return static_cast<uint32_t>(static_cast<uint64_t>(us * (1.0 - drift_)) + start_us_);
  }
  bool read_imu(qf::fw::ImuReading* out, bool* ok) override {
    if (!imu_new_) return false;
    imu_new_ = false;
    *out = imu_;
    *ok = imu_ok_;
    return true;
  }
  bool read_ranges(qf::fw::RangeReading* front, qf::fw::RangeReading* left) override {
    if (!ranges_new_) return false;
    ranges_new_ = false;
    *front = front_;
    *left = left_;
    return true;
  }
  void write_esc(const uint16_t pulse_us[4]) override {
    for (int i = 0; i < 4; ++i) esc_[i] = pulse_us[i];
    esc_changed_ = true;
  }
  size_t serial_read(uint8_t* buf, size_t cap) override {
    const ssize_t n = ::read(fd_, buf, cap);
    return n > 0 ? static_cast<size_t>(n) : 0;
  }
  void serial_write(const uint8_t* buf, size_t len) override {
    // Nobody reading (the port closed): the bytes are lost, as on USB without a host.
    const ssize_t n = ::write(fd_, buf, len);
    if (n < static_cast<ssize_t>(len)) ++tx_dropped_;
  }

  void set_imu(const qf::fw::ImuReading& r, bool ok) { imu_ = r; imu_ok_ = ok; imu_new_ = true; }
  void set_ranges(const qf::fw::RangeReading& f, const qf::fw::RangeReading& l) {
    front_ = f; left_ = l; ranges_new_ = true;
  }
  bool take_esc_change(uint16_t out[4]) {
    if (!esc_changed_) return false;
    esc_changed_ = false;
    for (int i = 0; i < 4; ++i) out[i] = esc_[i];
    return true;
  }
  uint32_t tx_dropped() const { return tx_dropped_; }

 private:
  int fd_;
  double drift_;
  uint32_t start_us_;
  std::chrono::steady_clock::time_point epoch_;
  qf::fw::ImuReading imu_;
  bool imu_ok_ = true, imu_new_ = false;
  qf::fw::RangeReading front_, left_;
  bool ranges_new_ = false;
  uint16_t esc_[4] = {qf::fw::kEscStopUs, qf::fw::kEscStopUs, qf::fw::kEscStopUs,
                      qf::fw::kEscStopUs};
  bool esc_changed_ = false;
  uint32_t tx_dropped_ = 0;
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
                 bool* reset) {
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
  } else if (cmd == "curve") {
    std::string text;
    in >> text;
    const float t = std::strtof(text.c_str(), nullptr);  // also "nan", "inf"
    const uint16_t pulse = curve.pulse_for(t);
    std::printf("curve %s %u %.6f\n", text.c_str(), pulse, curve.thrust_for(pulse));
  } else if (cmd == "reset") {
    *reset = true;
  } else if (cmd == "quit") {
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  int fd = -1;
  double drift_ppm = 0.0;
  uint32_t start_us = 0;
  qf::fw::Config config;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string key = argv[i];
    if (key == "--fd") fd = std::atoi(argv[i + 1]);
    else if (key == "--command-timeout-ms")
      config.command_timeout_us = static_cast<uint32_t>(std::atof(argv[i + 1]) * 1000.0);
    else if (key == "--clock-drift-ppm") drift_ppm = std::atof(argv[i + 1]);
    else if (key == "--clock-start-us")
      start_us = static_cast<uint32_t>(std::strtoul(argv[i + 1], nullptr, 10));
    else {
      std::fprintf(stderr, "teensy_host: unknown option %s\n", key.c_str());
      return 2;
    }
  }
  if (fd < 0) {
    std::fprintf(stderr, "teensy_host: --fd N (the serial port's file descriptor) is required\n");
    return 2;
  }
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
  fcntl(0, F_SETFL, fcntl(0, F_GETFL) | O_NONBLOCK);
  signal(SIGTERM, on_signal);
  signal(SIGINT, on_signal);
  signal(SIGPIPE, SIG_IGN);

  HostHardware hw(fd, drift_ppm, start_us);
  alignas(qf::fw::Firmware) unsigned char storage[sizeof(qf::fw::Firmware)];
  auto* fw = new (storage) qf::fw::Firmware(hw, config);
  fw->begin();
  std::printf("boot %u\n", hw.micros());
  std::fflush(stdout);
  std::string pending;
  uint32_t boots = 1;
  bool running = true;
  while (running && !g_stop) {
    pollfd fds[2] = {{0, POLLIN, 0}, {fd, POLLIN, 0}};
    poll(fds, 2, 1);  // 1 ms: the Teensy's loop runs far faster; this is plenty here
    char buf[4096];
    ssize_t n;
    bool reset = false;
    while ((n = ::read(0, buf, sizeof(buf))) > 0) pending.append(buf, static_cast<size_t>(n));
    if (n == 0) running = false;  // the plant side went away
    size_t nl;
    while ((nl = pending.find('\n')) != std::string::npos) {
      if (!handle_line(pending.substr(0, nl), hw, config.curve, &reset)) running = false;
      pending.erase(0, nl + 1);
    }
    if (reset) {
      fw->~Firmware();
      hw.boot();
      fw = new (storage) qf::fw::Firmware(hw, config);
      fw->begin();
      ++boots;
      std::printf("boot %u\n", hw.micros());
    }
    fw->loop();
    uint16_t esc[4];
    if (hw.take_esc_change(esc)) {
      std::printf("esc %u %u %u %u %u %.6f %.6f %.6f %.6f %d\n", hw.micros(), esc[0], esc[1],
                  esc[2], esc[3], config.curve.thrust_for(esc[0]),
                  config.curve.thrust_for(esc[1]), config.curve.thrust_for(esc[2]),
                  config.curve.thrust_for(esc[3]), fw->armed() ? 1 : 0);
    }
    std::fflush(stdout);
  }
  const qf::fw::Counters& c = fw->counters();
  const qf::proto::DecoderStats& s = fw->rx_stats();
  std::printf(
      "stats boots=%u commands_valid=%u commands_ignored=%u commands_clamped=%u "
      "watchdog_trips=%u host_hellos=%u frames_sent=%u imu_samples=%u lidar_samples=%u "
      "rx_frames=%u rx_crc_errors=%u rx_resyncs=%u tx_dropped=%u flags=%u armed=%d\n",
      boots, c.commands_valid, c.commands_ignored, c.commands_clamped, c.watchdog_trips,
      c.host_hellos, c.frames_sent, c.imu_samples, c.lidar_samples, s.frames, s.crc_errors,
      s.resyncs, hw.tx_dropped(), fw->flags(), fw->armed() ? 1 : 0);
  std::fflush(stdout);
  fw->~Firmware();
  return 0;
}
