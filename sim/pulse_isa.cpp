#include "sim/pulse_isa.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>

#include "sensor_model/errors.hpp"
#include "sim/simulator_internals.hpp"

namespace zenea::sim {
namespace {

constexpr PulseIsa kIsas[] = {PulseIsa::kPortable, PulseIsa::kAvx2, PulseIsa::kAvx512};

bool built(PulseIsa isa) {
#if defined(ZENEA_PULSE_DISPATCH)
  (void)isa;
  return true;
#else
  return isa == PulseIsa::kPortable;
#endif
}

// Whether this CPU (and its operating system, which must save the wider registers: libgcc's
// check includes it) runs the copy: AVX-512 as x86-64-v4 has it, its five subsets by name.
bool cpu_runs(PulseIsa isa) {
#if !defined(__x86_64__) && !defined(__i386__)
  return isa == PulseIsa::kPortable;
#else
  switch (isa) {
    case PulseIsa::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
             __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512vl");
    case PulseIsa::kAvx2:
      return __builtin_cpu_supports("avx2");
    default:
      return true;
  }
#endif
}

}  // namespace

const char* to_string(PulseIsa isa) {
  switch (isa) {
    case PulseIsa::kAvx2:
      return "avx2";
    case PulseIsa::kAvx512:
      return "avx512";
    default:
      return "portable";
  }
}

std::vector<PulseIsa> runnable_pulse_isas() {
  std::vector<PulseIsa> isas;
  for (const PulseIsa isa : kIsas)
    if (built(isa) && cpu_runs(isa)) isas.push_back(isa);
  return isas;
}

PulseIsa chosen_pulse_isa() {
  const std::vector<PulseIsa> runnable = runnable_pulse_isas();
  const char* forced = std::getenv("ZENEA_PULSE_ISA");
  if (!forced || !*forced) return runnable.back();
  const std::string name = forced;
  const auto* isa = std::find_if(std::begin(kIsas), std::end(kIsas),
                                 [&](PulseIsa i) { return name == to_string(i); });
  if (isa == std::end(kIsas))
    throw ConfigError("ZENEA_PULSE_ISA=" + name + ": must be portable, avx2 or avx512");
  if (!built(*isa))
    throw ConfigError("ZENEA_PULSE_ISA=" + name +
                      ": this build has the portable per-pulse path only (ZENEA_PULSE_DISPATCH "
                      "was OFF)");
  if (!cpu_runs(*isa))
    throw ConfigError("ZENEA_PULSE_ISA=" + name + ": this CPU lacks the instructions");
  return *isa;
}

detail::MakeChunkWorker detail::chunk_worker_factory(PulseIsa isa) {
#if defined(ZENEA_PULSE_DISPATCH)
  if (isa == PulseIsa::kAvx512) return zenea_pulse_worker_avx512;
  if (isa == PulseIsa::kAvx2) return zenea_pulse_worker_avx2;
#endif
  (void)isa;
  return zenea_pulse_worker_portable;
}

}  // namespace zenea::sim
