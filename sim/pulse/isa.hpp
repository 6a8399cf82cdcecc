#pragma once
// sim/pulse/ is the simulator's per-pulse path, compiled once per instruction set (portable, AVX2,
// AVX-512; sim/CMakeLists.txt), each copy in its own namespace zenea::sim::ZENEA_PULSE_NAMESPACE,
// with every symbol but its entry made local to that copy, so that no copy's code can stand in for
// another's or for the rest of the program's (docs/simulator.md, "Instruction sets").

#ifndef ZENEA_PULSE_NAMESPACE
#error \
    "sim/pulse/ is compiled once per instruction set with ZENEA_PULSE_NAMESPACE set (sim/CMakeLists.txt)"
#endif

#include <cstddef>

#include "sensor_model/beam_geometry.hpp"

namespace zenea::sim::ZENEA_PULSE_NAMESPACE {

// One laser's pulses over a window of kLanes consecutive firings, a firing per lane: cast as one
// Embree packet (one beam sweeping 0.17 deg per firing at 600 rpm: far more coherent packets than
// the 64 beams of one firing, which fan over 27 deg).
inline constexpr std::size_t kLanes = sensor::kBeamLanes;

}  // namespace zenea::sim::ZENEA_PULSE_NAMESPACE
