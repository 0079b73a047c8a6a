// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// Host test driver of firmware/teensy/protocol: one command a line on stdin, answers on
// stdout, so test/test_teensy_protocol.py can check that the C++ and the Python sides of
// the protocol agree. Build: g++ -std=c++17 -I../protocol protocol_roundtrip.cpp
// ../protocol/protocol.cpp -o protocol_roundtrip
//
//   crc HEX                      -> crc 0xXXXX
//   cobs HEX / uncobs HEX        -> cobs HEX / uncobs HEX (COBS of the bytes, or the inverse)
//   feed HEX                     -> one line per completed item, into one running decoder:
//                                   frame type=T seq=S <fields> wire=HEX (re-encoded) |
//                                   error kind=K nbytes=N
//   stats                        -> stats frames=.. crc_errors=.. ... (the decoder's counters)
//   reset                        -> a fresh decoder (ok)
//   encode TYPE SEQ ARGS...      -> wire HEX | error nonfinite | error usage
//     hello PV MAJOR MINOR PATCH ID CAUSE ACKF ACKA ACKF_SEQ
//     heartbeat STAMP ACKF ACKA ACKF_SEQ      arming STAMP STATE REASON
//     imu STAMP QW QX QY QZ GX GY GZ AX AY AZ CALIB  (SI: 1, rad/s, m/s^2)
//     lidar STAMP FRONT_M FRONT_STATUS LEFT_M LEFT_STATUS   fault STAMP FLAGS CRC BAD TXD
//     battery STAMP VOLTAGE_V FLAGS
//     motor STAMP T1 T2 T3 T4 ARMED      (thrust in N)
//     (H2) sensor_status STAMP {STATE CAUSE ERRORS STARTS}x3 KHZ LOOP_MAX OVERRUNS FUSION CAL
//          bringup STAMP MODE MOTOR PULSE REMAINING RESULT
//          curve ID T1..T11 (N) U1..U11 (us)   sensor_config FUSION
//          motor_test MOTOR BY_THRUST VALUE DURATION_MS LIMIT_MN CONFIRM
//          esc_cal STAGE CONFIRM
//   seq SEQ IS_HELLO             -> event first|in_order|gap lost=N|restart
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "protocol.hpp"

using namespace qf::proto;

namespace {

bool parse_hex(const std::string& hex, std::vector<uint8_t>* out) {
  if (hex.size() % 2) return false;
  for (size_t i = 0; i < hex.size(); i += 2) {
    char* end = nullptr;
    const std::string byte = hex.substr(i, 2);
    const long v = std::strtol(byte.c_str(), &end, 16);
    if (*end) return false;
    out->push_back(static_cast<uint8_t>(v));
  }
  return true;
}

std::string to_hex(const uint8_t* p, size_t n) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) { s += digits[p[i] >> 4]; s += digits[p[i] & 15]; }
  return s;
}

std::string g17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string ack_fields(const Ack& a) {
  std::ostringstream o;
  o << " ack_flags=" << +a.flags << " ack_arming_seq=" << a.arming_seq
    << " ack_fault_seq=" << a.fault_seq;
  return o.str();
}

Ack ack_args(uint32_t flags, uint32_t arming, uint32_t fault) {
  Ack a;
  a.flags = static_cast<uint8_t>(flags);
  a.arming_seq = static_cast<uint16_t>(arming);
  a.fault_seq = static_cast<uint16_t>(fault);
  return a;
}

std::string fields(const Frame& f) {
  std::ostringstream o;
  switch (f.type) {
    case MsgType::kHello:
      o << "protocol_version=" << +f.hello.protocol_version << " firmware_major="
        << +f.hello.firmware_major << " firmware_minor=" << +f.hello.firmware_minor
        << " firmware_patch=" << +f.hello.firmware_patch << " firmware_id="
        << f.hello.firmware_id << " reset_cause=" << +f.hello.reset_cause
        << ack_fields(f.hello.ack);
      break;
    case MsgType::kHeartbeat:
      o << "stamp_us=" << f.heartbeat.stamp_us << ack_fields(f.heartbeat.ack);
      break;
    case MsgType::kImu: {
      const char* q[4] = {"qw", "qx", "qy", "qz"};
      const char* a[3] = {"x", "y", "z"};
      o << "stamp_us=" << f.imu.stamp_us;
      for (int i = 0; i < 4; ++i)
        o << " " << q[i] << "=" << f.imu.quat_wxyz[i] << " " << q[i] << "_si="
          << g17(quat_si(f.imu.quat_wxyz[i]));
      for (int i = 0; i < 3; ++i)
        o << " g" << a[i] << "=" << f.imu.gyro[i] << " g" << a[i] << "_si="
          << g17(gyro_si(f.imu.gyro[i]));
      for (int i = 0; i < 3; ++i)
        o << " a" << a[i] << "=" << f.imu.accel[i] << " a" << a[i] << "_si="
          << g17(accel_si(f.imu.accel[i]));
      o << " calibration=" << +f.imu.calibration;
      break;
    }
    case MsgType::kLidar:
      o << "stamp_us=" << f.lidar.stamp_us << " front_mm=" << f.lidar.front_mm
        << " front_si=" << g17(mm_si(f.lidar.front_mm)) << " front_status="
        << +f.lidar.front_status << " left_mm=" << f.lidar.left_mm << " left_si="
        << g17(mm_si(f.lidar.left_mm)) << " left_status=" << +f.lidar.left_status;
      break;
    case MsgType::kArmingState:
      o << "stamp_us=" << f.arming.stamp_us << " state=" << +f.arming.state << " reason="
        << +f.arming.reason;
      break;
    case MsgType::kFault:
      o << "stamp_us=" << f.fault.stamp_us << " flags=" << f.fault.flags
        << " rx_crc_errors=" << f.fault.rx_crc_errors << " rx_bad_frames="
        << f.fault.rx_bad_frames << " tx_dropped=" << f.fault.tx_dropped;
      break;
    case MsgType::kBattery:
      o << "stamp_us=" << f.battery.stamp_us << " voltage_mv=" << f.battery.voltage_mv
        << " voltage_si=" << g17(mv_si(f.battery.voltage_mv)) << " flags="
        << +f.battery.flags;
      break;
    case MsgType::kMotorCommand:
      o << "sample_stamp_us=" << f.motor.sample_stamp_us;
      for (int i = 0; i < 4; ++i)
        o << " t" << i + 1 << "=" << f.motor.thrust_mn[i] << " t" << i + 1 << "_si="
          << g17(mn_si(f.motor.thrust_mn[i]));
      o << " armed=" << +f.motor.armed;
      break;
    // ---- H2 ----
    case MsgType::kSensorStatus: {
      const SensorStatus& s = f.sensor_status;
      o << "stamp_us=" << s.stamp_us;
      for (int i = 0; i < kSensorCount; ++i)
        o << " s" << i << "_state=" << +s.sensor[i].state << " s" << i << "_cause="
          << +s.sensor[i].cause << " s" << i << "_errors=" << s.sensor[i].errors << " s" << i
          << "_starts=" << s.sensor[i].starts;
      o << " i2c_khz=" << s.i2c_khz << " loop_max_us=" << s.loop_max_us
        << " loop_overruns=" << s.loop_overruns << " fusion=" << +s.fusion
        << " calibration=" << +s.calibration;
      break;
    }
    case MsgType::kBringupStatus:
      o << "stamp_us=" << f.bringup.stamp_us << " mode=" << +f.bringup.mode << " motor="
        << +f.bringup.motor << " pulse_us=" << f.bringup.pulse_us << " remaining_ms="
        << f.bringup.remaining_ms << " result=" << +f.bringup.result;
      break;
    case MsgType::kThrustCurve:
      o << "curve_id=" << f.curve.curve_id;
      for (int i = 0; i < kCurvePoints; ++i)
        o << " t" << i << "=" << f.curve.thrust_mn[i] << " t" << i << "_si="
          << g17(mn_si(f.curve.thrust_mn[i])) << " u" << i << "=" << f.curve.pulse_us[i];
      break;
    case MsgType::kSensorConfig:
      o << "fusion=" << +f.sensor_config.fusion;
      break;
    case MsgType::kMotorTest:
      o << "motor=" << +f.motor_test.motor << " by_thrust=" << +f.motor_test.by_thrust
        << " value=" << f.motor_test.value << " duration_ms=" << f.motor_test.duration_ms
        << " limit_mn=" << f.motor_test.limit_mn << " confirm=" << f.motor_test.confirm;
      break;
    case MsgType::kEscCalibration:
      o << "stage=" << +f.esc_cal.stage << " confirm=" << f.esc_cal.confirm;
      break;
    // ---- end H2 ----
  }
  return o.str();
}

std::string encode_command(std::istringstream& in) {
  std::string type;
  unsigned long seq = 0;
  if (!(in >> type >> seq)) return "error usage";
  std::vector<std::string> args;
  for (std::string a; in >> a;) args.push_back(a);
  auto d = [&](size_t i) { return std::strtod(args[i].c_str(), nullptr); };
  auto u = [&](size_t i) {
    return static_cast<uint32_t>(std::strtoul(args[i].c_str(), nullptr, 10));
  };
  Frame f;
  f.seq = static_cast<uint16_t>(seq);
  bool ok = true;
  if (type == "hello" && args.size() == 9) {
    f.type = MsgType::kHello;
    f.hello.protocol_version = static_cast<uint8_t>(u(0));
    f.hello.firmware_major = static_cast<uint8_t>(u(1));
    f.hello.firmware_minor = static_cast<uint8_t>(u(2));
    f.hello.firmware_patch = static_cast<uint8_t>(u(3));
    f.hello.firmware_id = u(4);
    f.hello.reset_cause = static_cast<uint8_t>(u(5));
    f.hello.ack = ack_args(u(6), u(7), u(8));
  } else if (type == "heartbeat" && args.size() == 4) {
    f.type = MsgType::kHeartbeat;
    f.heartbeat.stamp_us = u(0);
    f.heartbeat.ack = ack_args(u(1), u(2), u(3));
  } else if (type == "imu" && args.size() == 12) {
    f.type = MsgType::kImu;
    const double q[4] = {d(1), d(2), d(3), d(4)};
    const double g[3] = {d(5), d(6), d(7)};
    const double a[3] = {d(8), d(9), d(10)};
    ok = imu_from_si(u(0), q, g, a, static_cast<uint8_t>(u(11)), &f.imu);
  } else if (type == "lidar" && args.size() == 5) {
    f.type = MsgType::kLidar;
    ok = lidar_from_si(u(0), d(1), static_cast<uint8_t>(u(2)), d(3),
                       static_cast<uint8_t>(u(4)), &f.lidar);
  } else if (type == "motor" && args.size() == 6) {
    f.type = MsgType::kMotorCommand;
    const double t[4] = {d(1), d(2), d(3), d(4)};
    ok = motor_from_si(u(0), t, u(5) != 0, &f.motor);
  } else if (type == "arming" && args.size() == 3) {
    f.type = MsgType::kArmingState;
    f.arming.stamp_us = u(0);
    f.arming.state = static_cast<uint8_t>(u(1));
    f.arming.reason = static_cast<uint8_t>(u(2));
  } else if (type == "battery" && args.size() == 3) {
    f.type = MsgType::kBattery;
    ok = battery_from_si(u(0), d(1), static_cast<uint8_t>(u(2)), &f.battery);
  } else if (type == "fault" && args.size() == 5) {
    f.type = MsgType::kFault;
    f.fault.stamp_us = u(0);
    f.fault.flags = u(1);
    f.fault.rx_crc_errors = static_cast<uint16_t>(u(2));
    f.fault.rx_bad_frames = static_cast<uint16_t>(u(3));
    f.fault.tx_dropped = static_cast<uint16_t>(u(4));
  // ---- H2 ----
  } else if (type == "sensor_status" && args.size() == 18) {
    f.type = MsgType::kSensorStatus;
    SensorStatus& s = f.sensor_status;
    s.stamp_us = u(0);
    for (int i = 0; i < kSensorCount; ++i) {
      const size_t b = 1 + 4 * static_cast<size_t>(i);
      s.sensor[i].state = static_cast<uint8_t>(u(b));
      s.sensor[i].cause = static_cast<uint8_t>(u(b + 1));
      s.sensor[i].errors = static_cast<uint16_t>(u(b + 2));
      s.sensor[i].starts = static_cast<uint16_t>(u(b + 3));
    }
    s.i2c_khz = static_cast<uint16_t>(u(13));
    s.loop_max_us = static_cast<uint16_t>(u(14));
    s.loop_overruns = static_cast<uint16_t>(u(15));
    s.fusion = static_cast<uint8_t>(u(16));
    s.calibration = static_cast<uint8_t>(u(17));
  } else if (type == "bringup" && args.size() == 6) {
    f.type = MsgType::kBringupStatus;
    f.bringup.stamp_us = u(0);
    f.bringup.mode = static_cast<uint8_t>(u(1));
    f.bringup.motor = static_cast<uint8_t>(u(2));
    f.bringup.pulse_us = static_cast<uint16_t>(u(3));
    f.bringup.remaining_ms = static_cast<uint16_t>(u(4));
    f.bringup.result = static_cast<uint8_t>(u(5));
  } else if (type == "curve" && args.size() == 1 + 2 * kCurvePoints) {
    f.type = MsgType::kThrustCurve;
    double t[kCurvePoints];
    uint16_t us[kCurvePoints];
    for (int i = 0; i < kCurvePoints; ++i) {
      t[i] = d(1 + static_cast<size_t>(i));
      us[i] = static_cast<uint16_t>(u(1 + kCurvePoints + static_cast<size_t>(i)));
    }
    ok = curve_from_si(u(0), t, us, &f.curve);
  } else if (type == "sensor_config" && args.size() == 1) {
    f.type = MsgType::kSensorConfig;
    f.sensor_config.fusion = static_cast<uint8_t>(u(0));
  } else if (type == "motor_test" && args.size() == 6) {
    f.type = MsgType::kMotorTest;
    f.motor_test.motor = static_cast<uint8_t>(u(0));
    f.motor_test.by_thrust = static_cast<uint8_t>(u(1));
    f.motor_test.value = static_cast<uint16_t>(u(2));
    f.motor_test.duration_ms = static_cast<uint16_t>(u(3));
    f.motor_test.limit_mn = static_cast<uint16_t>(u(4));
    f.motor_test.confirm = u(5);
  } else if (type == "esc_cal" && args.size() == 2) {
    f.type = MsgType::kEscCalibration;
    f.esc_cal.stage = static_cast<uint8_t>(u(0));
    f.esc_cal.confirm = u(1);
  // ---- end H2 ----
  } else {
    return "error usage";
  }
  if (!ok) return "error nonfinite";
  uint8_t wire[kMaxWireFrame];
  const size_t n = encode_frame(f, wire, sizeof wire);
  return "wire " + to_hex(wire, n);
}

}  // namespace

int main() {
  FrameDecoder decoder;
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string cmd;
    in >> cmd;
    if (cmd == "crc") {
      std::string hex;
      in >> hex;
      std::vector<uint8_t> bytes;
      if (!parse_hex(hex, &bytes)) { std::cout << "error usage\n"; continue; }
      char b[16];
      std::snprintf(b, sizeof b, "0x%04X", crc16_ccitt_false(bytes.data(), bytes.size()));
      std::cout << "crc " << b << "\n";
    } else if (cmd == "cobs" || cmd == "uncobs") {
      std::string hex;
      in >> hex;
      std::vector<uint8_t> bytes;
      if (!parse_hex(hex, &bytes)) { std::cout << "error usage\n"; continue; }
      std::vector<uint8_t> out(bytes.size() + bytes.size() / 254 + 2);
      const size_t n = cmd == "cobs"
          ? cobs_encode(bytes.data(), bytes.size(), out.data(), out.size())
          : cobs_decode(bytes.data(), bytes.size(), out.data(), out.size());
      if (n == 0 && !(cmd == "uncobs" && bytes.size() == 1 && bytes[0] == 1))
        std::cout << "error cobs\n";
      else
        std::cout << cmd << " " << to_hex(out.data(), n) << "\n";
    } else if (cmd == "feed") {
      std::string hex;
      in >> hex;
      std::vector<uint8_t> bytes;
      if (!parse_hex(hex, &bytes)) { std::cout << "error usage\n"; continue; }
      for (uint8_t byte : bytes) {
        Frame f;
        DecodeError e = DecodeError::kNone;
        size_t nbytes = 0;
        const auto r = decoder.push(byte, &f, &e, &nbytes);
        if (r == FrameDecoder::Result::kFrame) {
          uint8_t wire[kMaxWireFrame];
          const size_t n = encode_frame(f, wire, sizeof wire);
          std::cout << "frame type=" << +static_cast<uint8_t>(f.type) << " seq=" << f.seq
                    << " " << fields(f) << " wire=" << to_hex(wire, n) << "\n";
        } else if (r == FrameDecoder::Result::kError) {
          std::cout << "error kind=" << decode_error_name(e) << " nbytes=" << nbytes << "\n";
        }
      }
      std::cout << "end\n";
    } else if (cmd == "stats") {
      const DecoderStats& s = decoder.stats();
      std::cout << "stats frames=" << s.frames << " bytes_in=" << s.bytes_in
                << " cobs_errors=" << s.cobs_errors << " short_frames=" << s.short_frames
                << " crc_errors=" << s.crc_errors << " unknown_types=" << s.unknown_types
                << " length_errors=" << s.length_errors << " bad_fields=" << s.bad_fields
                << " overlong_frames=" << s.overlong_frames << " resyncs=" << s.resyncs
                << " bytes_discarded=" << s.bytes_discarded << "\n";
    } else if (cmd == "reset") {
      decoder = FrameDecoder();
      std::cout << "ok\n";
    } else if (cmd == "encode") {
      std::cout << encode_command(in) << "\n";
    } else if (cmd == "seq") {
      static SequenceTracker tracker;
      unsigned long seq = 0, hello = 0;
      in >> seq >> hello;
      const auto ev = tracker.observe(static_cast<uint16_t>(seq), hello != 0);
      switch (ev) {
        case SequenceTracker::Event::kFirst: std::cout << "event first\n"; break;
        case SequenceTracker::Event::kInOrder: std::cout << "event in_order\n"; break;
        case SequenceTracker::Event::kGap:
          std::cout << "event gap lost=" << tracker.last_lost() << "\n"; break;
        case SequenceTracker::Event::kRestart: std::cout << "event restart\n"; break;
      }
    } else if (!cmd.empty()) {
      std::cout << "error usage\n";
    }
    std::cout.flush();
  }
  return 0;
}
