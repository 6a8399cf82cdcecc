#include "sensor_model/revolution.hpp"

#include <xxhash.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include "sensor_model/errors.hpp"
#include "sensor_model/firing_timing.hpp"
#include "sensor_model/packet_codec.hpp"

namespace zenea::sensor {
namespace {

constexpr int kUnitsPerTurn = kRotationUnitsPerTurn;
constexpr int kHalfTurnUnits = kUnitsPerTurn / 2;
constexpr std::uint64_t kProgressEveryPackets = 256;
constexpr std::size_t kModelVotePackets = 32;

// Alternating upper/lower block ids (packet_codec.hpp, detect_model).
bool is_hdl64e_layout(const DataPacket& packet) {
  return detect_model(packet) == SensorModel::kHdl64e;
}

std::uint16_t rotation_of(const FiringBlock& block) {
  return static_cast<std::uint16_t>(block.rotation_raw % kRotationUnitsPerTurn);
}

// Forward encoder advance from `from` to `to`, 0..35999 units.
int advance(std::uint16_t from, std::uint16_t to) {
  return (static_cast<int>(to) - static_cast<int>(from) + kUnitsPerTurn) % kUnitsPerTurn;
}

// Mean encoder step between the packet's distinct readings (0 if the head stands still).
double encoder_step(const DataPacket& packet) {
  int readings = 1;
  for (std::size_t b = 1; b < kBlocksPerPacket; ++b)
    if (rotation_of(packet.blocks[b]) != rotation_of(packet.blocks[b - 1])) ++readings;
  if (readings < 2) return 0.0;
  const int span = advance(rotation_of(packet.blocks.front()), rotation_of(packet.blocks.back()));
  return span >= kHalfTurnUnits ? 0.0 : static_cast<double>(span) / (readings - 1);
}

}  // namespace

void RevolutionConfig::validate() const {
  if (cut_azimuth_deg && !(*cut_azimuth_deg >= 0.0 && *cut_azimuth_deg < 360.0))
    throw ConfigError("RevolutionConfig.cut_azimuth_deg: must be in [0, 360) deg, got " +
                      std::to_string(*cut_azimuth_deg));
  if (!(gap_tolerance >= 1.05 && gap_tolerance <= 10.0))
    throw ConfigError("RevolutionConfig.gap_tolerance: must be in [1.05, 10], got " +
                      std::to_string(gap_tolerance));
  if (!(split_gap_s > 0.0))
    throw ConfigError("RevolutionConfig.split_gap_s: must be > 0, got " +
                      std::to_string(split_gap_s));
}

double HourClock::unwrap(std::uint32_t stamp_us_since_hour) {
  constexpr std::uint32_t kHalfHourUs = 1'800'000'000;
  if (last_us_ && stamp_us_since_hour<*last_us_&& * last_us_ - stamp_us_since_hour> kHalfHourUs)
    hour_start_s_ += 3600.0;
  last_us_ = stamp_us_since_hour;
  return hour_start_s_ + stamp_us_since_hour * 1e-6;
}

RevolutionAssembler::RevolutionAssembler(PointConverter converter, RevolutionConfig config,
                                         double hour_start_s)
    : converter_(std::move(converter)), config_(config), clock_(hour_start_s) {
  config_.validate();
  if (config_.cut_azimuth_deg) {
    cut_raw_ = static_cast<std::uint16_t>(std::lround(*config_.cut_azimuth_deg * 100.0) %
                                          kRotationUnitsPerTurn);
  }
}

void RevolutionAssembler::check_gaps(const DataPacket& packet, ReturnMode mode, double stamp_s) {
  if (last_stamp_s_) {
    const double dt_s = stamp_s - *last_stamp_s_;
    const double period_s = packet_period_s(converter_.model(), mode);
    if (dt_s <= 0.0) {
      ++stats_.stamp_regressions;
    } else if (dt_s > config_.gap_tolerance * period_s) {
      const auto missing = std::max<long long>(1, std::llround(dt_s / period_s) - 1);
      stats_.dropped_packets += static_cast<std::uint64_t>(missing);
      current_.dropped_packets += static_cast<std::size_t>(missing);
      ++stats_.gaps;
    }
  }
  if (last_rotation_) {
    const int step = advance(*last_rotation_, rotation_of(packet.blocks.front()));
    const double expected = encoder_step(packet);
    if (step >= kHalfTurnUnits || (expected > 0.0 && step > config_.gap_tolerance * expected + 1.0))
      ++stats_.azimuth_jumps;
  }
}

void RevolutionAssembler::add(const DataPacket& packet, bool after_clock_jump) {
  const ReturnMode mode = detect_return_mode(packet, converter_.model());
  const double stamp_s = clock_.unwrap(packet.stamp_us_since_hour);
  if (after_clock_jump && stats_.packets > 0) {
    close_current(false);
    last_rotation_.reset();
    last_first_rotation_.reset();
    last_stamp_s_.reset();
    segment_start_pending_ = true;
    ++stats_.clock_jumps;
    stats_.earlier_segments_s += stats_.last_stamp_s - stats_.segment_start_s;
    stats_.segment_start_s = stamp_s;
  }
  check_gaps(packet, mode, stamp_s);
  if (last_stamp_s_ && stamp_s - *last_stamp_s_ > config_.split_gap_s) {
    close_current(false);
    last_rotation_.reset();  // the cut is searched for afresh after the gap
  }

  // Encoder advance first block to first block: the RPM estimate (gaps shorter than half a
  // turn included, since both the angle and the time span them).
  if (last_stamp_s_ && last_first_rotation_) {
    const int turn = advance(*last_first_rotation_, rotation_of(packet.blocks.front()));
    if (turn < kHalfTurnUnits && stamp_s > *last_stamp_s_) {
      stats_.rotation_deg += turn * 0.01;
      stats_.rotation_time_s += stamp_s - *last_stamp_s_;
    }
  }
  if (stats_.packets == 0) stats_.first_stamp_s = stats_.segment_start_s = stamp_s;
  stats_.last_stamp_s = stamp_s;
  ++stats_.packets;

  // The first block whose encoder reading reaches the cut angle starts the next revolution.
  std::size_t cut_block = kBlocksPerPacket;
  std::optional<std::uint16_t> previous = last_rotation_;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    const std::uint16_t rotation = rotation_of(packet.blocks[b]);
    if (previous && cut_block == kBlocksPerPacket) {
      const int step = advance(*previous, rotation);
      const int to_cut = advance(*previous, cut_raw_);
      if (step > 0 && step < kHalfTurnUnits && to_cut > 0 && to_cut <= step) cut_block = b;
    }
    previous = rotation;
  }
  if (!current_has_packets_) current_started_at_cut_ = rotation_of(packet.blocks[0]) == cut_raw_;

  if (cut_block > 0) {
    convert_blocks(packet, 0, cut_block, stamp_s);
    ++current_.packets;
    current_has_packets_ = true;
  }
  if (cut_block < kBlocksPerPacket) {
    close_current(true);
    current_started_at_cut_ = true;
    convert_blocks(packet, cut_block, kBlocksPerPacket, stamp_s);
    ++current_.packets;
    current_has_packets_ = true;
  }
  last_rotation_ = previous;
  last_first_rotation_ = rotation_of(packet.blocks.front());
  last_stamp_s_ = stamp_s;
}

void RevolutionAssembler::convert_blocks(const DataPacket& packet, std::size_t first,
                                         std::size_t end, double stamp_s) {
  const std::size_t converted = current_.points.size();
  convert_block_range(packet, first, end, stamp_s);
  const auto packet_index = static_cast<std::uint32_t>(stats_.packets - 1);
  for (std::size_t i = converted; i < current_.points.size(); ++i)
    current_.points[i].packet = packet_index;
}

void RevolutionAssembler::convert_block_range(const DataPacket& packet, std::size_t first,
                                              std::size_t end, double stamp_s) {
  if (first == 0 && end == kBlocksPerPacket) {
    converter_.convert_packet(packet, stamp_s, current_.points);
    return;
  }
  // Blocks outside [first, end) become "no return" so that the converter's timing and
  // dual-return logic see the packet unchanged.
  scratch_ = packet;
  for (std::size_t b = 0; b < kBlocksPerPacket; ++b) {
    if (b >= first && b < end) continue;
    for (auto& laser_return : scratch_.blocks[b].returns) laser_return.distance_raw = 0;
  }
  converter_.convert_packet(scratch_, stamp_s, current_.points);
}

void RevolutionAssembler::close_current(bool ended_at_cut) {
  if (!current_has_packets_) return;
  const bool complete = current_started_at_cut_ && ended_at_cut;
  if (!complete) ++stats_.partial_revolutions;
  const std::size_t capacity = current_.points.size();
  if (complete || config_.keep_partial_revolutions) {
    current_.index = next_index_++;
    current_.segment_start = std::exchange(segment_start_pending_, false);
    if (current_.points.empty()) {
      current_.start_stamp_s = current_.end_stamp_s = last_stamp_s_.value_or(0.0);
    } else {
      const auto [lo, hi] =
          std::minmax_element(current_.points.begin(), current_.points.end(),
                              [](const Point& a, const Point& b) { return a.stamp_s < b.stamp_s; });
      current_.start_stamp_s = lo->stamp_s;
      current_.end_stamp_s = hi->stamp_s;
    }
    ++stats_.revolutions;
    stats_.points += current_.points.size();
    ready_.push_back(std::move(current_));
  }
  current_ = Revolution{};
  current_.points.reserve(capacity);
  current_has_packets_ = false;
}

void RevolutionAssembler::finish() { close_current(false); }

bool RevolutionAssembler::pop(Revolution& revolution) {
  if (ready_.empty()) return false;
  revolution = std::move(ready_.front());
  ready_.pop_front();
  return true;
}

// ---------------------------------------------------------------------------------------------

void CaptureConfig::validate() const {
  pcap.validate();
  conversion.validate();
  revolution.validate();
  if (status_scan_packets < kStatusSequencePackets)
    throw ConfigError("CaptureConfig.status_scan_packets: must be >= 4160 (one sequence), got " +
                      std::to_string(status_scan_packets));
  require_config(reorder_window_packets >= 1 && reorder_window_packets <= 4096,
                 "CaptureConfig.reorder_window_packets", "in [1, 4096]");
  require_config(clock_jump_s >= 0.01 && clock_jump_s <= 3600.0, "CaptureConfig.clock_jump_s",
                 "in [0.01, 3600] s");
}

namespace {

std::optional<DataPacket> decode_or_nullopt(const CapturedPacket& captured) {
  try {
    return decode_packet(captured.payload);
  } catch (const InputError&) {
    return std::nullopt;
  }
}

// The calibration of an HDL-64E from its status bytes: the first complete rolling sequence.
std::optional<StatusUnitInfo> scan_status_bytes(const std::filesystem::path& path,
                                                const CaptureConfig& config) {
  PcapReader reader(path, config.pcap);
  StatusCycleReader status;
  CapturedPacket captured;
  for (std::uint64_t n = 0; n < config.status_scan_packets && reader.next(captured); ++n) {
    if (const auto packet = decode_or_nullopt(captured)) status.feed(*packet);
    if (status.unit_info()) return status.unit_info();
  }
  return std::nullopt;
}

}  // namespace

CaptureReader::CaptureReader(const std::filesystem::path& pcap,
                             std::optional<Calibration> calibration, CaptureConfig config)
    : path_(pcap), config_((config.validate(), config)), reader_(pcap, config.pcap) {
  // The model by majority over the first packets: a single HDL-32E packet can look like a
  // VLP-16 one (packet_codec.hpp), a capture cannot.
  CapturedPacket captured, first_captured;
  std::array<std::size_t, 4> votes{};
  while (pending_.size() < kModelVotePackets && reader_.next(captured)) {
    const auto packet = decode_or_nullopt(captured);
    const SensorModel model = packet ? detect_model(*packet) : SensorModel::kUnknown;
    if (model == SensorModel::kUnknown) {
      ++undecodable_;
      continue;
    }
    if (pending_.empty()) first_captured = captured;
    ++votes[static_cast<std::size_t>(model)];
    pending_.push_back(arrival_of(*packet, captured));
  }
  if (pending_.empty()) {
    const PcapStats& s = reader_.stats();
    throw InputError(path_.string() + ": no Velodyne data packet on UDP port " +
                     std::to_string(config_.pcap.data_port) + " (" + std::to_string(s.records) +
                     " records: " + std::to_string(s.position_packets) + " position, " +
                     std::to_string(s.foreign_packets) + " foreign, " +
                     std::to_string(s.truncated_frames) + " truncated, " +
                     std::to_string(s.wrong_size_packets) + " of the wrong size, " +
                     std::to_string(undecodable_) + " undecodable)" +
                     (s.cut_at_offset ? "; the file is cut inside the record at byte offset " +
                                            std::to_string(*s.cut_at_offset)
                                      : ""));
  }
  model_ = static_cast<SensorModel>(std::max_element(votes.begin(), votes.end()) - votes.begin());
  // Packets of the other block layout (64E vs. 32E/VLP-16) cannot be decoded as this model.
  std::erase_if(pending_, [&](const Arrival& arrival) {
    const bool mismatch = is_hdl64e_layout(arrival.packet) != (model_ == SensorModel::kHdl64e);
    mismatched_ += mismatch ? 1 : 0;
    return mismatch;
  });
  return_mode_ = detect_return_mode(pending_.front().packet, model_);

  double hour_start_s = 0.0;
  if (config_.absolute_time) {
    const double record_s = static_cast<double>(first_captured.record_stamp_ns) * 1e-9;
    const double in_hour_s = pending_.front().packet.stamp_us_since_hour * 1e-6;
    hour_start_s = std::round((record_s - in_hour_s) / 3600.0) * 3600.0;
  }

  if (calibration) {
    calibration_ = std::move(*calibration);
  } else if (model_ == SensorModel::kHdl64e) {
    const auto info = scan_status_bytes(path_, config_);
    if (!info && config_.default_hdl64e_calibration_fallback) {
      calibration_ = default_hdl64e_calibration();
    } else if (!info) {
      throw InputError(path_.string() + ": HDL-64E capture without a calibration, and its first " +
                       std::to_string(config_.status_scan_packets) +
                       " data packets hold no complete status-byte calibration sequence (4160 "
                       "packets from the UNIT# marker); pass --calib FILE");
    } else {
      calibration_ = info->calibration;
      calibration_.source = path_.string() + " (status bytes)";
      calibration_from_status_ = true;
    }
  } else if (model_ == SensorModel::kHdl32e) {
    calibration_ = hdl32e_calibration();
  } else {
    calibration_ = vlp16_calibration();
  }
  assembler_ = std::make_unique<RevolutionAssembler>(
      PointConverter(calibration_, model_, config_.conversion), config_.revolution, hour_start_s);
}

CaptureReader::Arrival CaptureReader::arrival_of(DataPacket packet,
                                                 const CapturedPacket& captured) {
  return {packet, static_cast<double>(captured.record_stamp_ns) * 1e-9,
          XXH3_64bits(captured.payload.data(), captured.payload.size())};
}

bool CaptureReader::read_arrival(Arrival& arrival) {
  CapturedPacket captured;
  while (reader_.next(captured)) {
    if (progress_ && reader_.stats().data_packets % kProgressEveryPackets == 0)
      progress_(reader_.bytes_read(), reader_.file_size());
    auto decoded = decode_or_nullopt(captured);
    if (!decoded) {
      ++undecodable_;
      continue;
    }
    if (is_hdl64e_layout(*decoded) != (model_ == SensorModel::kHdl64e)) {
      ++mismatched_;
      continue;
    }
    arrival = arrival_of(*decoded, captured);
    return true;
  }
  return false;
}

void CaptureReader::receive(Arrival arrival) {
  constexpr double kHourS = 3600.0;
  const double stamp_s = arrival.packet.stamp_us_since_hour * 1e-6;
  double sensor_s = stamp_s;
  if (last_received_) {
    // The step on the sensor clock (across its hourly wrap) against the record clock's.
    double step_s = std::remainder(stamp_s - last_received_->stamp_s, kHourS);
    const double record_step_s = arrival.record_s - last_received_->record_s;
    if (std::abs(step_s - record_step_s) > config_.clock_jump_s) {
      // A jump or reset: what came before it goes out first, in order, and the window starts
      // afresh on the record clock's step.
      while (!window_.empty()) release_oldest();
      jump_before_next_release_ = true;
      last_released_s_.reset();
      step_s = record_step_s;
    }
    sensor_s = last_received_->sensor_s + step_s;
  }
  last_received_ = Received{sensor_s, stamp_s, arrival.record_s};

  const auto same = [&](std::uint64_t hash) { return hash == arrival.payload_hash; };
  if (std::any_of(window_.begin(), window_.end(),
                  [&](const Waiting& w) { return same(w.arrival.payload_hash); }) ||
      std::any_of(released_hashes_.begin(), released_hashes_.end(), same)) {
    ++duplicates_;
    return;
  }
  if (last_released_s_ && sensor_s < *last_released_s_) {
    ++late_;
    return;
  }
  const auto place = std::upper_bound(window_.begin(), window_.end(), sensor_s,
                                      [](double s, const Waiting& w) { return s < w.sensor_s; });
  if (place != window_.end()) ++reordered_;
  window_.insert(place, Waiting{sensor_s, arrival});
  if (window_.size() > config_.reorder_window_packets) release_oldest();
}

void CaptureReader::release_oldest() {
  Waiting oldest = window_.front();
  window_.pop_front();
  last_released_s_ = oldest.sensor_s;
  released_hashes_.push_back(oldest.arrival.payload_hash);
  if (released_hashes_.size() > config_.reorder_window_packets) released_hashes_.pop_front();
  if (model_ == SensorModel::kHdl64e) status_.feed(oldest.arrival.packet);
  assembler_->add(oldest.arrival.packet, std::exchange(jump_before_next_release_, false));
}

bool CaptureReader::next(Revolution& revolution) {
  for (;;) {
    if (assembler_->pop(revolution)) return true;
    if (finished_) return false;
    Arrival arrival;
    if (!pending_.empty()) {
      receive(pending_.front());
      pending_.pop_front();
    } else if (read_arrival(arrival)) {
      receive(arrival);
    } else if (!window_.empty()) {
      release_oldest();
    } else {
      assembler_->finish();
      finished_ = true;
      if (progress_) progress_(reader_.bytes_read(), reader_.file_size());
    }
  }
}

CaptureStats CaptureReader::stats() const {
  return {reader_.stats(), assembler_->stats(), undecodable_, mismatched_,
          duplicates_,     reordered_,          late_};
}

std::vector<std::string> CaptureReader::warnings() const {
  const std::string file = path_.string() + ": ";
  const std::string window = std::to_string(config_.reorder_window_packets);
  const auto n = [](std::uint64_t count) { return std::to_string(count); };
  const PcapStats& pcap = reader_.stats();
  std::vector<std::string> lines;
  if (pcap.cut_at_offset)
    lines.push_back(file + "cut inside the record at byte offset " + n(*pcap.cut_at_offset) +
                    " (its last " + n(pcap.cut_bytes) + " bytes): read the " +
                    n(pcap.data_packets) + " data packets before it (--strict refuses)");
  if (duplicates_ > 0) lines.push_back(file + n(duplicates_) + " duplicate packets dropped");
  if (reordered_ > 0)
    lines.push_back(file + n(reordered_) + " packets out of sensor-clock order put back in order");
  if (late_ > 0)
    lines.push_back(file + n(late_) + " packets further out of order than the reorder window (" +
                    window + " packets) dropped");
  if (const auto jumps = assembler_->stats().clock_jumps; jumps > 0)
    lines.push_back(file + n(jumps) +
                    " sensor-clock jumps or resets (against the pcap record clock): the "
                    "trajectory starts a new segment after each");
  return lines;
}

}  // namespace zenea::sensor
