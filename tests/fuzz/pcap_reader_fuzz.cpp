// libFuzzer target: any bytes through PcapReader (libpcap on an fmemopen stream) and the packet
// decoder. Only zenea::InputError may escape the reader; crashes, leaks and UB are findings.

#include <cstddef>
#include <cstdint>
#include <span>

#include "sensor_model/errors.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/pcap_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    auto reader = zenea::sensor::PcapReader::from_memory(std::span(data, size), "fuzz.pcap");
    zenea::sensor::CapturedPacket packet;
    while (reader.next(packet)) {
      const auto decoded = zenea::sensor::decode_packet(packet.payload);
      const auto model = zenea::sensor::detect_model(decoded);
      if (model != zenea::sensor::SensorModel::kUnknown)
        (void)zenea::sensor::detect_return_mode(decoded, model);
    }
  } catch (const zenea::InputError&) {
  }
  return 0;
}
