// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The Teensy wire protocol, firmware side (docs/teensy_protocol.md is the specification;
// quadfloat_ros/bridge/protocol.py is the host side). Plain C++17: no Arduino, no heap,
// no exceptions, so it builds for the Teensy 3.6 and with g++ on the host.
//
// On the wire: 0x00, COBS(type u8, seq u16, payload, crc u16), 0x00, little-endian;
// CRC-16/CCITT-FALSE over type, seq and payload. Messages hold the wire integers (what
// the BNO055 and VL53L0X registers give); the *_from_si helpers quantise SI values the
// way the host does (round half away from zero, saturate).
#pragma once

#include <cstddef>
#include <cstdint>

namespace qf {
namespace proto {

constexpr uint8_t kProtocolVersion = 2;
constexpr size_t kHeaderSize = 3;   // type u8, seq u16
constexpr size_t kCrcSize = 2;
constexpr size_t kMaxPayload = 64;
constexpr size_t kMaxRawFrame = kHeaderSize + kMaxPayload + kCrcSize;             // 69
constexpr size_t kMaxEncodedFrame = kMaxRawFrame + (kMaxRawFrame + 253) / 254;    // 70
constexpr size_t kMaxWireFrame = kMaxEncodedFrame + 2;                            // + delimiters

// Scaling, wire LSB per SI unit (BNO055 datasheet units).
constexpr double kQuatLsb = 16384.0;          // Q14
constexpr double kGyroLsbPerDps = 16.0;
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr double kAccelLsbPerMps2 = 100.0;
constexpr double kMmPerM = 1000.0;
constexpr double kMnPerN = 1000.0;
constexpr double kMvPerV = 1000.0;

enum class MsgType : uint8_t {
  kHello = 0x01,
  kHeartbeat = 0x02,
  kImu = 0x10,
  kLidar = 0x11,
  kArmingState = 0x12,
  kFault = 0x13,
  kBattery = 0x14,
  kMotorCommand = 0x20,
  // ---- H2 (sensor health, thrust curve, bring-up): 0x15-0x1F Teensy -> host,
  // 0x21-0x2F host -> Teensy ----
  kSensorStatus = 0x15,
  kBringupStatus = 0x16,
  kThrustCurve = 0x21,
  kSensorConfig = 0x22,
  kMotorTest = 0x23,
  kEscCalibration = 0x24,
  // ---- end H2 ----
};

enum RangeStatus : uint8_t {
  kRangeValid = 0, kSigmaFail = 1, kSignalFail = 2, kMinRangeFail = 3, kPhaseFail = 4,
  kHardwareFail = 5, kNoUpdate = 255,
};
enum ArmState : uint8_t { kDisarmed = 0, kArmed = 1 };
enum ArmReason : uint8_t {
  kBoot = 0, kHostRequest = 1, kCommandTimeout = 2, kFaultReason = 3, kEscPowerLost = 4,
};
enum FaultFlag : uint32_t {
  kImuNotResponding = 1u << 0, kTofFrontFail = 1u << 1, kTofLeftFail = 1u << 2,
  kFaultCommandTimeout = 1u << 3, kCommandRejected = 1u << 4, kHostVersionMismatch = 1u << 5,
  kRxOverflow = 1u << 6, kLoopOverrun = 1u << 7, kEscNotReady = 1u << 8,
  // ---- arming and transmit path (bits 9-15) ----
  kTxOverflow = 1u << 9,        // a frame could not be queued in the last second
  kArmLatched = 1u << 10,       // stop until armed = 0, then armed = 1 with zero thrust
  kNoHost = 1u << 11,           // no valid host HELLO yet: no output
  kArmThrustNotZero = 1u << 12, // armed = 1 refused: a thrust was not zero
  // ---- H2: bits 16-23 ----
  kI2cSlow = 1u << 16,            // the I2C clock is not the configured one (a begin() reset it)
  kSensorRestarting = 1u << 17,    // a sensor is being (re)started: loop passes may be long
  kImuUncalibrated = 1u << 18,    // CALIB_STAT below 3 for what the fusion mode uses
  kNoCalibrationStored = 1u << 19,  // no valid BNO055 offsets in EEPROM (calibrates from scratch)
  kNoThrustCurve = 1u << 20,      // no valid THRUST_CURVE from the host: arming refused
  kBringupActive = 1u << 21,      // a motor test or an ESC calibration drives an ESC
  // ---- end H2 ----
};
// What the Teensy's reset controller (RCM_SRS0/1) says started this boot (HELLO).
enum ResetCause : uint8_t {
  kResetUnknown = 0, kResetPowerOn = 1, kResetPin = 2, kResetWatchdog = 3,
  kResetLowVoltage = 4, kResetLockup = 5, kResetSoftware = 6, kResetFault = 7,
  kResetClockLoss = 8,
};
// Acknowledgement bits of a host HELLO / HEARTBEAT (which ack_*_seq fields hold a seq).
enum AckFlag : uint8_t { kAckArming = 1u << 0, kAckFault = 1u << 1 };
// Battery flags.
enum BatteryFlag : uint8_t { kEscPowerPresent = 1u << 0 };

// The acknowledgement a host HELLO or HEARTBEAT carries: the seq of the last ARMING_STATE
// and FAULT frames it received (valid where `flags` says). Zero from the Teensy.
struct Ack {
  uint8_t flags = 0;
  uint16_t arming_seq = 0, fault_seq = 0;
};
// ---- H2: sensor health, thrust curve and bring-up frames (docs/teensy_protocol.md 3.x) ----
constexpr int kSensorCount = 3;  // SENSOR_STATUS order: IMU, front VL53L0X, left VL53L0X
enum SensorState : uint8_t { kSensorUp = 0, kSensorDown = 1, kSensorStarting = 2 };
// Why a sensor read or start failed. 1..4 are Wire's endTransmission() codes.
enum SensorCause : uint8_t {
  kCauseNone = 0, kCauseI2cTooLong = 1, kCauseI2cAddressNack = 2, kCauseI2cDataNack = 3,
  kCauseI2cBus = 4, kCauseI2cShortRead = 5, kCauseChipId = 6, kCauseStuckData = 7,
  kCauseBadData = 8, kCauseRangeTimeout = 9, kCauseInitFailed = 10, kCauseStartTimeout = 11,
};
enum FusionMode : uint8_t { kFusionNdof = 0, kFusionImuPlus = 1 };
enum CalibrationStore : uint8_t { kCalNone = 0, kCalRestored = 1, kCalSaved = 2 };
enum BringupMode : uint8_t { kBringupIdle = 0, kBringupMotorTest = 1, kBringupEscHigh = 2,
                             kBringupEscLow = 3 };
enum BringupResult : uint8_t {
  kBringupRunning = 0, kBringupDone = 1, kBringupRefusedArmed = 2, kBringupRefusedConfirm = 3,
  kBringupRefusedLimit = 4, kBringupStoppedLinkLoss = 5, kBringupStoppedTimeLimit = 6,
  kBringupAborted = 7, kBringupRefusedBadRequest = 8,
};
constexpr uint32_t kBringupConfirm = 0x50524F50u;  // "PROP" little-endian: props are off
constexpr int kCurvePoints = 11;

struct SensorHealth {
  uint8_t state = kSensorDown, cause = kCauseNone;
  uint16_t errors = 0, starts = 0;
};
struct SensorStatus {
  uint32_t stamp_us = 0;
  SensorHealth sensor[kSensorCount];
  uint16_t i2c_khz = 0;          // the bus clock the firmware checked last
  uint16_t loop_max_us = 0;      // the longest loop pass since the last SENSOR_STATUS
  uint16_t loop_overruns = 0;    // passes over the loop budget since boot (saturates)
  uint8_t fusion = kFusionNdof;
  uint8_t calibration = kCalNone;
};
struct BringupStatus {
  uint32_t stamp_us = 0;
  uint8_t mode = kBringupIdle, motor = 0;
  uint16_t pulse_us = 0, remaining_ms = 0;
  uint8_t result = kBringupDone;
};
struct ThrustCurveMsg {
  uint32_t curve_id = 0;
  uint16_t thrust_mn[kCurvePoints] = {};
  uint16_t pulse_us[kCurvePoints] = {};
};
struct SensorConfig { uint8_t fusion = kFusionNdof; };
struct MotorTest {
  uint8_t motor = 0;             // 1..4; 0 = stop
  uint8_t by_thrust = 0;         // 0: value is a pulse (us), 1: a thrust (mN)
  uint16_t value = 0;
  uint16_t duration_ms = 0;
  uint16_t limit_mn = 0;         // props-off thrust limit: refused above it
  uint32_t confirm = 0;          // kBringupConfirm, or refused
};
struct EscCalibration {
  uint8_t stage = 0;             // 0 abort, 1 high (max pulse), 2 low (stop pulse)
  uint32_t confirm = 0;
};
// ---- end H2 ----

struct Hello {
  uint8_t protocol_version = kProtocolVersion;
  uint8_t firmware_major = 0, firmware_minor = 0, firmware_patch = 0;
  uint32_t firmware_id = 0;
  uint8_t reset_cause = kResetUnknown;  // Teensy: why it booted (host: 0)
  Ack ack;
};
struct Heartbeat { uint32_t stamp_us = 0; Ack ack; };
struct ImuSample {
  uint32_t stamp_us = 0;
  int16_t quat_wxyz[4] = {0, 0, 0, 0};   // 1/16384
  int16_t gyro[3] = {0, 0, 0};           // 1/16 dps
  int16_t accel[3] = {0, 0, 0};          // 1/100 m/s^2
  uint8_t calibration = 0;               // BNO055 CALIB_STAT
};
struct LidarRanges {
  uint32_t stamp_us = 0;
  uint16_t front_mm = 0; uint8_t front_status = kNoUpdate;
  uint16_t left_mm = 0; uint8_t left_status = kNoUpdate;
};
struct MotorCommand {
  uint32_t sample_stamp_us = 0;
  uint16_t thrust_mn[4] = {0, 0, 0, 0};
  uint8_t armed = 0;
};
struct ArmingState { uint32_t stamp_us = 0; uint8_t state = kDisarmed; uint8_t reason = kBoot; };
struct Fault {
  uint32_t stamp_us = 0; uint32_t flags = 0;
  uint16_t rx_crc_errors = 0; uint16_t rx_bad_frames = 0;
  uint16_t tx_dropped = 0;   // frames that could not be queued since boot (saturates)
};
struct Battery { uint32_t stamp_us = 0; uint16_t voltage_mv = 0; uint8_t flags = 0; };

// One frame; only the member named by `type` is meaningful.
struct Frame {
  MsgType type = MsgType::kHeartbeat;
  uint16_t seq = 0;
  Hello hello; Heartbeat heartbeat; ImuSample imu; LidarRanges lidar;
  MotorCommand motor; ArmingState arming; Fault fault; Battery battery;
  // ---- H2 ----
  SensorStatus sensor_status; BringupStatus bringup; ThrustCurveMsg curve;
  SensorConfig sensor_config; MotorTest motor_test; EscCalibration esc_cal;
  // ---- end H2 ----
};

// Payload size of a type, or -1 if the type is unknown.
int payload_size(uint8_t type);

uint16_t crc16_ccitt_false(const uint8_t* data, size_t len);

// COBS; return the output length, or 0 if `cap` is too small (encode) or the input is
// not valid COBS (decode).
size_t cobs_encode(const uint8_t* in, size_t len, uint8_t* out, size_t cap);
size_t cobs_decode(const uint8_t* in, size_t len, uint8_t* out, size_t cap);

// value * lsb rounded half away from zero, clamped to [lo, hi]; non-finite -> `ok` false.
int32_t quantise(double value, double lsb, int32_t lo, int32_t hi, bool* ok);

// SI -> wire, as the host's dataclasses do; false if a value is not finite.
bool imu_from_si(uint32_t stamp_us, const double quat_wxyz[4], const double gyro_rad_s[3],
                 const double accel_mps2[3], uint8_t calibration, ImuSample* out);
bool lidar_from_si(uint32_t stamp_us, double front_m, uint8_t front_status, double left_m,
                   uint8_t left_status, LidarRanges* out);
bool motor_from_si(uint32_t sample_stamp_us, const double thrust_n[4], bool armed,
                   MotorCommand* out);
bool battery_from_si(uint32_t stamp_us, double voltage_v, uint8_t flags, Battery* out);
// H2: a thrust curve in N (quantised to mN as the host does); false if one is not finite.
bool curve_from_si(uint32_t curve_id, const double thrust_n[kCurvePoints],
                   const uint16_t pulse_us[kCurvePoints], ThrustCurveMsg* out);
// Wire -> SI.
inline double quat_si(int16_t v) { return v / kQuatLsb; }
inline double gyro_si(int16_t v) { return v / kGyroLsbPerDps / kRadToDeg; }
inline double accel_si(int16_t v) { return v / kAccelLsbPerMps2; }
inline double mm_si(uint16_t v) { return v / kMmPerM; }
inline double mn_si(uint16_t v) { return v / kMnPerN; }
inline double mv_si(uint16_t v) { return v / kMvPerV; }

// The wire bytes of `frame` (both delimiters included) into `out`; 0 if cap < needed.
size_t encode_frame(const Frame& frame, uint8_t* out, size_t cap);

enum class DecodeError : uint8_t {
  kNone = 0, kCobs, kShortFrame, kCrc, kUnknownType, kLength, kBadFields, kOverlong,
};
const char* decode_error_name(DecodeError e);   // the host's counter names

// Decode one raw (COBS-decoded) frame.
DecodeError decode_raw(const uint8_t* raw, size_t len, Frame* out);

struct DecoderStats {
  uint32_t frames = 0, bytes_in = 0;
  uint32_t cobs_errors = 0, short_frames = 0, crc_errors = 0, unknown_types = 0;
  uint32_t length_errors = 0, bad_fields = 0, overlong_frames = 0;
  uint32_t resyncs = 0, bytes_discarded = 0;
};

// Byte-at-a-time streaming decoder with a fixed buffer (same rules as the host's
// FrameDecoder: candidates between 0x00 delimiters, empty ones idle, overlong ones
// discarded up to the next delimiter).
class FrameDecoder {
 public:
  enum class Result : uint8_t { kNothing, kFrame, kError };
  // Feed one byte. kFrame: `*frame` holds it; kError: `*error`, `*nbytes` say what.
  Result push(uint8_t byte, Frame* frame, DecodeError* error, size_t* nbytes);
  const DecoderStats& stats() const { return stats_; }

 private:
  void count(DecodeError e, size_t nbytes);
  uint8_t buf_[kMaxEncodedFrame];
  size_t len_ = 0;
  bool hunting_ = false;
  size_t hunted_ = 0;
  DecoderStats stats_;
};

// Sequence-gap and restart detection (same rules as the host's SequenceTracker).
class SequenceTracker {
 public:
  enum class Event : uint8_t { kFirst, kInOrder, kGap, kRestart };
  Event observe(uint16_t seq, bool is_hello);
  uint32_t lost() const { return lost_; }
  uint32_t gaps() const { return gaps_; }
  uint32_t restarts() const { return restarts_; }
  uint16_t last_lost() const { return last_lost_; }

 private:
  bool started_ = false;
  uint16_t expected_ = 0, last_lost_ = 0;
  uint32_t lost_ = 0, gaps_ = 0, restarts_ = 0;
};

}  // namespace proto
}  // namespace qf
