// Copyright 2026 Quad-float developers
// SPDX-License-Identifier: Apache-2.0
//
// Host test driver of the firmware's fail-safe rules that need no link (core/firmware.hpp),
// one command a line on stdin, for test/test_teensy_failsafe.py:
//
//   rcm SRS0 SRS1 MARKER   -> cause N          (reset_cause_from_rcm; hex or decimal)
//   esc T_US MV            -> esc present=P ready=R   (one EscPower, 6 V on, 0.5 V
//                                                     hysteresis, 3 s start-up)
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>

#include "firmware.hpp"

int main() {
  qf::fw::EscPower power;
  const qf::fw::Config config;
  std::string line;
  while (std::getline(std::cin, line)) {
    std::istringstream in(line);
    std::string cmd, a, b, c;
    in >> cmd >> a >> b >> c;
    auto num = [](const std::string& s) { return std::strtoul(s.c_str(), nullptr, 0); };
    if (cmd == "rcm") {
      std::printf("cause %u\n", qf::fw::reset_cause_from_rcm(static_cast<uint8_t>(num(a)),
                                                             static_cast<uint8_t>(num(b)),
                                                             num(c) != 0));
    } else if (cmd == "esc") {
      power.update(static_cast<uint16_t>(num(b)), static_cast<uint32_t>(num(a)),
                   config.esc_power_on_mv, config.esc_power_hysteresis_mv,
                   config.esc_arming_us);
      std::printf("esc present=%d ready=%d\n", power.present() ? 1 : 0, power.ready() ? 1 : 0);
    } else if (!cmd.empty()) {
      std::printf("error usage\n");
    }
    std::fflush(stdout);
  }
  return 0;
}
