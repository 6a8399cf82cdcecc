#pragma once
// Byte-exact encoding and decoding of the 1206-byte Velodyne data packet, and recognition of
// the sensor model and return mode from one packet. Layout: docs/packet-format.md and
// ../shared/reference/hdl64e-format.md section 2.2.

#include <cstdint>
#include <span>
#include <string_view>

#include "sensor_model/packet.hpp"

namespace zenea::sensor {

/// Writes `packet` into `out` exactly as a sensor would (little-endian fields).
void encode_packet(const DataPacket& packet, PacketBytes& out);
PacketBytes encode_packet(const DataPacket& packet);

/// Parses a UDP payload. Throws InputError if the size is not 1206 bytes or a block id is
/// neither 0xEEFF nor 0xDDFF (the message gives the byte offset and the value found).
DataPacket decode_packet(std::span<const std::uint8_t> bytes);

/// HDL-64E by the alternating upper/lower block ids (block 1 = 0xDDFF, block 2 = 0xEEFF, as
/// VeloView does; bytes 1204/1205 are the status cycle there). An all-0xEEFF packet is an
/// HDL-32E or a VLP-16: factory byte 1205 = 0x22 says VLP-16; otherwise (0x21 is also found on
/// real VLP-16 units) the azimuth advance per block and the VLP-16's repeated firing sequence
/// (channels k and k+16 are the same laser 55 us apart) decide. kUnknown for anything else.
SensorModel detect_model(const DataPacket& packet);

/// HDL-64E: dual when blocks 0 and 2 carry the same rotation (S3, as VeloView), else strongest
/// (strongest and last cannot be told apart from a 64E data packet: the status cycle says).
/// HDL-32E / VLP-16: factory byte 1204 (0x37 strongest, 0x38 last, 0x39 dual).
ReturnMode detect_return_mode(const DataPacket& packet, SensorModel model);

std::string_view to_string(SensorModel model);
std::string_view to_string(ReturnMode mode);

}  // namespace zenea::sensor
