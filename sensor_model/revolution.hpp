#pragma once
// Packets -> revolutions. RevolutionAssembler cuts the stream where the encoder angle wraps
// (or crosses a configured cut angle), at block granularity as VeloView splits frames, reports
// gaps, and unwraps the sensor's hourly microsecond clock into a monotonic stamp_s.
// CaptureReader is the one-stop API on top: pcap file in, calibrated revolutions out.
// Rules and the real captures' figures: docs/pcap.md. Frame of the points: ROS sensor frame
// (x forward, y left, z up), metres.

#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sensor_model/calibration.hpp"
#include "sensor_model/packet.hpp"
#include "sensor_model/pcap_io.hpp"
#include "sensor_model/point.hpp"
#include "sensor_model/point_conversion.hpp"
#include "sensor_model/status_cycle.hpp"

namespace zenea::sensor {

struct RevolutionConfig {
  /// Encoder angle [0, 360) deg at which a revolution starts; empty = at the wrap (0 deg).
  /// The cut is on the block's encoder reading, not on the per-laser corrected azimuth.
  std::optional<double> cut_azimuth_deg;
  /// A packet interval longer than gap_tolerance x the model's packet period is a gap; an
  /// encoder step longer than gap_tolerance x the packet's own step is an azimuth jump.
  double gap_tolerance = 1.5;
  /// A stamp interval longer than this ends the revolution in progress (partial) and starts a
  /// new one: a stop-and-go capture, recorded only while stopped, would otherwise join the end
  /// of one stop and the start of the next, metres apart, into one revolution. 0.05 s is half
  /// a turn at 600 RPM.
  double split_gap_s = 0.05;
  /// The first revolution (started mid-turn) and the last (ended by the stream) are partial;
  /// they are counted, and emitted only if this is set.
  bool keep_partial_revolutions = false;
  void validate() const;  // cut in [0, 360), gap_tolerance in [1.05, 10], split_gap_s > 0
};

struct AssemblyStats {
  std::uint64_t packets = 0;
  std::uint64_t revolutions = 0;                   // emitted
  std::uint64_t partial_revolutions = 0;           // first/last, emitted only with keep_partial
  std::uint64_t points = 0;                        // in emitted revolutions
  std::uint64_t dropped_packets = 0;               // estimated from the packet stamps
  std::uint64_t gaps = 0;                          // stamp intervals that showed dropped packets
  std::uint64_t azimuth_jumps = 0;                 // encoder steps too long (or backwards)
  std::uint64_t stamp_regressions = 0;             // packet stamps not increasing
  std::uint64_t clock_jumps = 0;                   // sensor-clock jumps and resets (new segments)
  double first_stamp_s = 0.0, last_stamp_s = 0.0;  // of the capture; of the last segment
  double segment_start_s = 0.0;                    // first stamp of the last segment
  double earlier_segments_s = 0.0;  // the durations of the segments before it, summed
  double rotation_deg = 0.0;        // encoder advance summed over consecutive packets
  double rotation_time_s = 0.0;     // the time over which rotation_deg was summed

  /// The time the capture covers: its segments' spans summed (a clock jump is not time).
  double duration_s() const {
    return packets > 1 ? earlier_segments_s + (last_stamp_s - segment_start_s) : 0.0;
  }
  double rpm() const {
    return rotation_time_s > 0 ? rotation_deg / 360.0 / rotation_time_s * 60.0 : 0;
  }
};

/// The sensor's clock counts microseconds since the top of the hour and wraps every hour; this
/// keeps counting hours so that stamps stay monotonic (a backwards step of over half an hour is
/// the wrap).
class HourClock {
 public:
  explicit HourClock(double hour_start_s = 0.0) : hour_start_s_(hour_start_s) {}
  double unwrap(std::uint32_t stamp_us_since_hour);

 private:
  double hour_start_s_;
  std::optional<std::uint32_t> last_us_;
};

class RevolutionAssembler {
 public:
  /// `hour_start_s`: the time of the top of the hour of the first packet (0 = stamps count
  /// from that hour).
  RevolutionAssembler(PointConverter converter, RevolutionConfig config = {},
                      double hour_start_s = 0.0);

  /// `after_clock_jump`: the sensor clock jumped or was reset before this packet (CaptureReader
  /// tells from the pcap record clock); the revolution in progress ends there, no gap is counted
  /// across it, and the next revolution emitted is marked Revolution::segment_start.
  void add(const DataPacket& packet, bool after_clock_jump = false);
  /// End of stream: closes the revolution in progress (partial).
  void finish();
  /// The oldest completed revolution, if any.
  bool pop(Revolution& revolution);

  const AssemblyStats& stats() const { return stats_; }
  const PointConverter& converter() const { return converter_; }

 private:
  void check_gaps(const DataPacket& packet, ReturnMode mode, double stamp_s);
  void close_current(bool complete);
  void convert_blocks(const DataPacket& packet, std::size_t first, std::size_t end, double stamp_s);
  void convert_block_range(const DataPacket& packet, std::size_t first, std::size_t end,
                           double stamp_s);

  PointConverter converter_;
  RevolutionConfig config_;
  HourClock clock_;
  std::uint16_t cut_raw_ = 0;
  Revolution current_;
  bool current_started_at_cut_ = false;
  bool current_has_packets_ = false;
  std::optional<std::uint16_t> last_rotation_;        // last block's encoder reading
  std::optional<std::uint16_t> last_first_rotation_;  // first block's, previous packet
  std::optional<double> last_stamp_s_;
  std::uint64_t next_index_ = 0;
  bool segment_start_pending_ = false;
  std::deque<Revolution> ready_;
  AssemblyStats stats_;
  DataPacket scratch_;
};

struct CaptureConfig {
  PcapReaderConfig pcap;
  ConversionConfig conversion;
  RevolutionConfig revolution;
  /// true: stamps are Unix seconds, the packet clock anchored to the hour nearest the first
  /// data packet's pcap record time; false: seconds since the top of the first packet's hour.
  bool absolute_time = true;
  /// An HDL-64E read without a calibration looks this far for a complete status-byte sequence.
  std::uint64_t status_scan_packets = 3 * kStatusSequencePackets;
  /// Packets are put back in sensor-clock order within a window of this many (a network switch
  /// or recorder that reorders); one that arrives later than that is dropped and counted, and so
  /// is a byte-identical duplicate of a packet still in the window.
  std::size_t reorder_window_packets = 32;
  /// A sensor-clock step that differs from the pcap record clock's by more than this is a clock
  /// jump or reset: a new trajectory segment (Revolution::segment_start).
  double clock_jump_s = 1.0;
  /// An HDL-64E with neither a calibration given nor one in its status bytes: false throws
  /// InputError; true falls back to default_hdl64e_calibration() (for counting, `zenea info`).
  bool default_hdl64e_calibration_fallback = false;
  /// status_scan_packets >= 4160, reorder window 1..4096, clock_jump_s in [0.01, 3600], plus
  /// the members' validate()
  void validate() const;
};

struct CaptureStats {
  PcapStats pcap;
  AssemblyStats assembly;
  std::uint64_t undecodable_packets = 0;  // on the data port but not a valid packet
  std::uint64_t model_mismatches = 0;     // decodable, but not the model of the first packet
  std::uint64_t duplicate_packets = 0;    // byte-identical to one in the window: dropped
  std::uint64_t reordered_packets = 0;    // put back in sensor-clock order
  std::uint64_t late_packets = 0;         // later than the reorder window: dropped
};

using ProgressCallback = std::function<void(std::uint64_t bytes_read, std::uint64_t file_size)>;

/// A pcap file -> calibrated revolutions. HDL-32E and VLP-16 fall back to the built-in
/// calibrations; an HDL-64E without a calibration uses the one in its status bytes (the
/// S3 status cycle) and throws InputError (saying to pass --calib) if none is complete.
class CaptureReader {
 public:
  explicit CaptureReader(const std::filesystem::path& pcap,
                         std::optional<Calibration> calibration = {}, CaptureConfig config = {});

  /// The next revolution; false at the end of the capture.
  bool next(Revolution& revolution);

  SensorModel model() const { return model_; }
  ReturnMode return_mode() const { return return_mode_; }
  const Calibration& calibration() const { return calibration_; }
  /// True if calibration() was decoded from the status bytes.
  bool calibration_from_status_bytes() const { return calibration_from_status_; }
  /// What the status bytes read so far said (HDL-64E only).
  const StatusCycleReader& status() const { return status_; }
  CaptureStats stats() const;
  /// What the reader salvaged, one line each, naming the file: the cut it read up to, the
  /// duplicates and late packets it dropped, what it reordered, the clock jumps.
  std::vector<std::string> warnings() const;
  /// Called every few hundred packets and at the end with the file position.
  void set_progress_callback(ProgressCallback callback) { progress_ = std::move(callback); }

 private:
  /// A decoded packet of the capture's model and its pcap record time.
  struct Arrival {
    DataPacket packet;
    double record_s = 0.0;
    std::uint64_t payload_hash = 0;  // XXH3-64 of the payload: duplicates
  };
  /// In the reorder window: the arrival and its place on the sensor clock, unwrapped.
  struct Waiting {
    double sensor_s = 0.0;
    Arrival arrival;
  };
  static Arrival arrival_of(DataPacket packet, const CapturedPacket& captured);
  bool read_arrival(Arrival& arrival);
  /// Into the reorder window; may pass the oldest on to the assembler.
  void receive(Arrival arrival);
  void release_oldest();

  std::filesystem::path path_;
  CaptureConfig config_;
  PcapReader reader_;
  SensorModel model_ = SensorModel::kUnknown;
  ReturnMode return_mode_ = ReturnMode::kStrongest;
  Calibration calibration_;
  bool calibration_from_status_ = false;
  StatusCycleReader status_;
  std::unique_ptr<RevolutionAssembler> assembler_;
  std::deque<Arrival> pending_;  // read ahead to decide the model
  std::deque<Waiting> window_;   // sorted by sensor_s
  struct Received {
    double sensor_s = 0.0, stamp_s = 0.0, record_s = 0.0;
  };
  std::optional<Received> last_received_;
  std::deque<std::uint64_t> released_hashes_;  // of the last window's packets: duplicates
  std::optional<double> last_released_s_;
  bool jump_before_next_release_ = false;
  std::uint64_t undecodable_ = 0, mismatched_ = 0;
  std::uint64_t duplicates_ = 0, reordered_ = 0, late_ = 0;
  bool finished_ = false;
  ProgressCallback progress_;
};

}  // namespace zenea::sensor
