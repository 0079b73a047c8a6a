// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// The status LED's patterns (core/led.cpp) on the host, for test/test_firmware_led.py:
// one line a case, `FLAGS HOST_SEEN ARMED BRINGUP`, answered by 40 characters, the LED
// at each 50 ms of 2 s ('#' on, '.' off), and its fault code.
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

#include "led.hpp"

int main() {
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    unsigned long flags = 0;
    int host = 0, armed = 0, bringup = 0;
    if (!(in >> flags >> host >> armed >> bringup)) {
      std::cout << "error usage\n";
      continue;
    }
    qf::fw::LedInputs li;
    li.flags = static_cast<uint32_t>(flags);
    li.host_seen = host != 0;
    li.armed = armed != 0;
    li.bringup = bringup != 0;
    std::string out;
    for (uint32_t t = 0; t < 2000000; t += 50000) out += qf::fw::led_on(li, t + 10000) ? '#' : '.';
    std::cout << out << " " << qf::fw::led_fault_code(li.flags) << "\n";
  }
  return 0;
}
