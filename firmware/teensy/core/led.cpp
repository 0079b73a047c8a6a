// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
#include "led.hpp"

#include "protocol.hpp"

namespace qf {
namespace fw {

int led_fault_code(uint32_t flags) {
  if (flags & proto::kImuNotResponding) return 1;
  if (flags & (proto::kTofFrontFail | proto::kTofLeftFail)) return 2;
  if (flags & (proto::kI2cSlow | proto::kLoopOverrun)) return 3;
  if (flags & proto::kHostVersionMismatch) return 4;
  if (flags & proto::kFaultCommandTimeout) return 5;
  return 0;
}

bool led_on(const LedInputs& in, uint32_t now_us) {
  const uint32_t ms = now_us / 1000;
  if (in.bringup) return ms % 300 < 200;
  const int code = led_fault_code(in.flags);
  if (code > 0) {
    const uint32_t t = ms % 2000;  // blink k: on for 150 ms at 300 k ms
    return t < 300u * static_cast<uint32_t>(code) && t % 300 < 150;
  }
  if (in.armed) return true;
  if (in.flags & proto::kSensorRestarting) return ms % 200 < 100;
  if (!in.host_seen) return ms % 1000 < 500;
  return ms % 2000 < 100;
}

}  // namespace fw
}  // namespace qf
