#pragma once
// The simulator's per-pulse path (sim/pulse/) is built in copies for several instruction sets:
// portable x86-64 always, AVX2 and AVX-512 (x86-64-v4) unless the build turned them off
// (ZENEA_PULSE_DISPATCH). Every copy simulates the same bytes; the wider ones are faster. The
// simulator runs the widest copy this CPU has, or the one the environment variable
// ZENEA_PULSE_ISA names (portable, avx2 or avx512), to compare them. docs/simulator.md,
// "Instruction sets".

#include <vector>

namespace zenea::sim {

enum class PulseIsa { kPortable, kAvx2, kAvx512 };

/// "portable", "avx2", "avx512".
const char* to_string(PulseIsa isa);

/// The copies this build has and this CPU runs, narrowest first (kPortable always).
std::vector<PulseIsa> runnable_pulse_isas();

/// The copy a simulator built now runs: ZENEA_PULSE_ISA's if it is set (ConfigError naming it if
/// it is not one of the names, or a copy this build lacks or this CPU cannot run), else the
/// widest of runnable_pulse_isas().
PulseIsa chosen_pulse_isa();

}  // namespace zenea::sim
