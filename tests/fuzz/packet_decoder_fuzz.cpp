// libFuzzer target: arbitrary bytes through the packet decoder, model detection, point
// conversion for all three models and the status-cycle reader. Only zenea::InputError may
// escape the decoder; a decoded packet must re-encode to the same bytes.

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "sensor_model/calibration.hpp"
#include "sensor_model/errors.hpp"
#include "sensor_model/packet_codec.hpp"
#include "sensor_model/point_conversion.hpp"
#include "sensor_model/status_cycle.hpp"

using namespace zenea::sensor;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const PointConverter hdl64e(default_hdl64e_calibration(), SensorModel::kHdl64e);
  static const PointConverter hdl32e(hdl32e_calibration(), SensorModel::kHdl32e);
  static const PointConverter vlp16(vlp16_calibration(), SensorModel::kVlp16);
  static StatusCycleReader status;
  try {
    const DataPacket packet = decode_packet(std::span<const std::uint8_t>(data, size));
    const PacketBytes again = encode_packet(packet);
    if (std::memcmp(again.data(), data, kPacketBytes) != 0) __builtin_trap();
    const SensorModel model = detect_model(packet);
    (void)detect_return_mode(packet, model);
    std::vector<Point> points;
    hdl64e.convert_packet(packet, 1.0, points);
    hdl32e.convert_packet(packet, 1.0, points);
    vlp16.convert_packet(packet, 1.0, points);
    for (const Point& p : points) {
      if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m) ||
          !(p.intensity >= 0.0f && p.intensity <= 255.0f)) {
        __builtin_trap();
      }
    }
    status.feed(packet);
  } catch (const zenea::InputError&) {
  }
  return 0;
}
