// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The status LED (Teensy 3.6 pin 13): the boot stage or the fault, readable across a room
// without a host. A pure function of the firmware's state and the time, so the host tests
// the patterns (host/led_pattern.cpp); the sketch only writes the pin.
//
//   bring-up mode (motor test, ESC calibration)   fast flicker: 200 ms on, 100 ms off
//   fault                                         N short blinks every 2 s (N: led_fault_code)
//   armed                                         steady on
//   a sensor starting (boot)                      5 Hz: 100 ms on, 100 ms off
//   no host HELLO yet                             1 Hz: 500 ms on, 500 ms off
//   ready (host seen, disarmed, sensors up)       a 100 ms blip every 2 s
#pragma once

#include <cstdint>

namespace qf {
namespace fw {

struct LedInputs {
  uint32_t flags = 0;       // FAULT flags
  bool host_seen = false;   // a host HELLO of our version
  bool armed = false;
  bool bringup = false;     // a motor test or an ESC calibration runs
};

// The fault a blink count shows, most urgent first: 1 BNO055, 2 a VL53L0X, 3 the bus or
// the loop (I2C_SLOW, LOOP_OVERRUN), 4 the host's protocol version, 5 the command
// watchdog tripped; 0: none.
int led_fault_code(uint32_t flags);
// Whether the LED is on at `now_us`.
bool led_on(const LedInputs& in, uint32_t now_us);

}  // namespace fw
}  // namespace qf
