#include "tools/rosbag/bag_file.hpp"

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <nav_msgs/Path.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "sensor_model/errors.hpp"
#include "sensor_model/point_cloud_io.hpp"

namespace zenea::rosbag {
namespace {

ros::Time ros_time(double stamp_s) {
  if (!(stamp_s >= 0.0 && stamp_s < 4294967296.0))
    throw InputError("stamp " + std::to_string(stamp_s) +
                     " s: a ROS 1 time must lie in [0, 2^32) s");
  ros::Time time;
  time.fromSec(stamp_s);
  return time;
}

/// A bag's record time: the message's stamp, but at least ros::TIME_MIN (1 ns), below which
/// rosbag refuses to record (scans without stamps, e.g. KITTI's .bin files, are at 0).
ros::Time record_time(const ros::Time& stamp) { return std::max(stamp, ros::TIME_MIN); }

std_msgs::Header header(double stamp_s, const std::string& frame_id) {
  std_msgs::Header h;
  h.stamp = ros_time(stamp_s);
  h.frame_id = frame_id;
  return h;
}

geometry_msgs::Pose pose_message(const Eigen::Isometry3d& T) {
  geometry_msgs::Pose pose;
  pose.position.x = T.translation().x();
  pose.position.y = T.translation().y();
  pose.position.z = T.translation().z();
  const Eigen::Quaterniond q(T.linear());
  pose.orientation.x = q.x();
  pose.orientation.y = q.y();
  pose.orientation.z = q.z();
  pose.orientation.w = q.w();
  return pose;
}

geometry_msgs::TransformStamped transform_message(const StampedTransform& t) {
  geometry_msgs::TransformStamped message;
  message.header = header(t.stamp_s, t.parent_frame);
  message.child_frame_id = t.child_frame;
  const geometry_msgs::Pose pose = pose_message(t.T_parent_child);
  message.transform.translation.x = pose.position.x;
  message.transform.translation.y = pose.position.y;
  message.transform.translation.z = pose.position.z;
  message.transform.rotation = pose.orientation;
  return message;
}

/// A PointField datatype (sensor_msgs/PointField.msg) as a record field; size 0 if unknown.
sensor::RecordScalar record_scalar(std::uint8_t type) {
  switch (type) {
    case sensor_msgs::PointField::INT8:
      return {'i', 1};
    case sensor_msgs::PointField::UINT8:
      return {'u', 1};
    case sensor_msgs::PointField::INT16:
      return {'i', 2};
    case sensor_msgs::PointField::UINT16:
      return {'u', 2};
    case sensor_msgs::PointField::INT32:
      return {'i', 4};
    case sensor_msgs::PointField::UINT32:
      return {'u', 4};
    case sensor_msgs::PointField::FLOAT32:
      return {'f', 4};
    case sensor_msgs::PointField::FLOAT64:
      return {'f', 8};
    default:
      return {'f', 0};
  }
}

/// Reads field values of any PointField datatype as double, in either byte order.
class FieldReader {
 public:
  FieldReader() = default;
  FieldReader(const sensor_msgs::PointField& field, bool big_endian)
      : offset_(field.offset), scalar_(record_scalar(field.datatype)), swap_(big_endian) {}
  explicit operator bool() const { return scalar_.size != 0; }
  std::size_t size() const { return scalar_.size; }
  std::size_t end() const { return offset_ + size(); }

  double read(const std::uint8_t* point) const {
    return sensor::load_record_scalar(reinterpret_cast<const char*>(point) + offset_, scalar_,
                                      swap_);
  }

 private:
  std::size_t offset_ = 0;
  sensor::RecordScalar scalar_{'f', 0};
  bool swap_ = false;
};

}  // namespace

// ---- Writing --------------------------------------------------------------------------------

struct BagWriter::Bag {
  ::rosbag::Bag bag;
};

BagWriter::BagWriter(const std::filesystem::path& path)
    : bag_(std::make_unique<Bag>()),
      path_(path),
      partial_path_(path.string() + ".tmp-" + std::to_string(::getpid())) {
  try {
    bag_->bag.open(partial_path_.string(), ::rosbag::bagmode::Write);
    bag_->bag.setCompression(::rosbag::compression::LZ4);
  } catch (const ::rosbag::BagException& e) {
    throw InputError(path.string() + ": cannot write a bag: " + e.what());
  }
}

BagWriter::~BagWriter() {
  if (!bag_) return;
  try {
    bag_->bag.close();
  } catch (...) {  // the partial file goes anyway
  }
  std::error_code ignored;
  std::filesystem::remove(partial_path_, ignored);
}

void BagWriter::write_cloud(const std::string& topic, const std::string& frame_id,
                            const sensor::Revolution& revolution) {
  sensor_msgs::PointCloud2 cloud;
  cloud.header = header(revolution.start_stamp_s, frame_id);
  sensor_msgs::PointCloud2Modifier modifier(cloud);
  modifier.setPointCloud2Fields(
      6, "x", 1, sensor_msgs::PointField::FLOAT32, "y", 1, sensor_msgs::PointField::FLOAT32, "z", 1,
      sensor_msgs::PointField::FLOAT32, "intensity", 1, sensor_msgs::PointField::FLOAT32, "ring", 1,
      sensor_msgs::PointField::UINT16, "time", 1, sensor_msgs::PointField::FLOAT32);
  modifier.resize(revolution.points.size());
  cloud.is_dense = true;
  cloud.is_bigendian = false;  // x86-64 and ARM hosts: the bytes below are little-endian
  std::uint8_t* out = cloud.data.data();
  for (const sensor::Point& p : revolution.points) {
    const float time_s = static_cast<float>(p.stamp_s - revolution.start_stamp_s);
    std::memcpy(out + 0, &p.x_m, 4);
    std::memcpy(out + 4, &p.y_m, 4);
    std::memcpy(out + 8, &p.z_m, 4);
    std::memcpy(out + 12, &p.intensity, 4);
    std::memcpy(out + 16, &p.ring, 2);
    std::memcpy(out + 18, &time_s, 4);
    out += cloud.point_step;
  }
  bag_->bag.write(topic, record_time(cloud.header.stamp), cloud);
}

void BagWriter::write_odometry(const std::string& topic, const Odometry& odometry) {
  nav_msgs::Odometry message;
  message.header = header(odometry.pose.stamp_s, odometry.pose.parent_frame);
  message.child_frame_id = odometry.pose.child_frame;
  message.pose.pose = pose_message(odometry.pose.T_parent_child);
  message.twist.twist.linear.x = odometry.linear_mps.x();
  message.twist.twist.linear.y = odometry.linear_mps.y();
  message.twist.twist.linear.z = odometry.linear_mps.z();
  message.twist.twist.angular.x = odometry.angular_radps.x();
  message.twist.twist.angular.y = odometry.angular_radps.y();
  message.twist.twist.angular.z = odometry.angular_radps.z();
  bag_->bag.write(topic, record_time(message.header.stamp), message);
}

void BagWriter::write_transforms(const std::string& topic,
                                 const std::vector<StampedTransform>& transforms) {
  if (transforms.empty()) return;
  tf2_msgs::TFMessage message;
  for (const auto& transform : transforms)
    message.transforms.push_back(transform_message(transform));
  bag_->bag.write(topic, record_time(message.transforms.front().header.stamp), message);
}

void BagWriter::write_path(const std::string& topic, const std::vector<StampedTransform>& poses) {
  if (poses.empty()) return;
  nav_msgs::Path path;
  path.header = header(poses.back().stamp_s, poses.back().parent_frame);
  for (const auto& pose : poses) {
    geometry_msgs::PoseStamped stamped;
    stamped.header = header(pose.stamp_s, pose.parent_frame);
    stamped.pose = pose_message(pose.T_parent_child);
    path.poses.push_back(stamped);
  }
  bag_->bag.write(topic, record_time(path.header.stamp), path);
}

void BagWriter::close() {
  try {
    bag_->bag.close();
  } catch (const ::rosbag::BagException& e) {
    throw InputError(path_.string() + ": cannot finish the bag: " + e.what());
  }
  bag_.reset();
  std::filesystem::rename(partial_path_, path_);
}

// ---- Reading --------------------------------------------------------------------------------

namespace {

void open_for_reading(::rosbag::Bag& bag, const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path))
    throw InputError(path.string() + ": no such bag file");
  try {
    bag.open(path.string(), ::rosbag::bagmode::Read);
  } catch (const ::rosbag::BagException& e) {
    throw InputError(path.string() + ": not a readable ROS 1 bag: " + e.what());
  }
}

}  // namespace

std::vector<BagTopic> bag_topics(const std::filesystem::path& path) {
  ::rosbag::Bag bag;
  open_for_reading(bag, path);
  std::vector<BagTopic> topics;
  ::rosbag::View view(bag);
  for (const ::rosbag::ConnectionInfo* connection : view.getConnections()) {
    const auto known = std::find_if(topics.begin(), topics.end(),
                                    [&](const BagTopic& t) { return t.name == connection->topic; });
    if (known == topics.end()) topics.push_back({connection->topic, connection->datatype, 0});
  }
  for (auto& topic : topics)
    topic.messages = ::rosbag::View(bag, ::rosbag::TopicQuery(topic.name)).size();
  std::sort(topics.begin(), topics.end(),
            [](const BagTopic& a, const BagTopic& b) { return a.name < b.name; });
  return topics;
}

struct BagCloudReader::View {
  std::filesystem::path path;
  BagCloudConfig config;
  ::rosbag::Bag bag;
  std::unique_ptr<::rosbag::View> view;
  ::rosbag::View::iterator next;
  std::uint64_t index = 0;
  std::optional<double> previous_stamp_s;

  sensor::Revolution convert(const sensor_msgs::PointCloud2& cloud);
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(path.string() + ": message " + std::to_string(index) + " of " + config.topic +
                     ": " + what);
  }
};

BagCloudReader::BagCloudReader(const std::filesystem::path& path, BagCloudConfig config)
    : view_(std::make_unique<View>()) {
  view_->path = path;
  view_->config = config;
  std::string clouds;
  bool found = false;
  for (const BagTopic& topic : bag_topics(path)) {
    if (topic.type != "sensor_msgs/PointCloud2") continue;
    clouds += (clouds.empty() ? "" : ", ") + topic.name;
    found = found || topic.name == config.topic;
  }
  if (!found)
    throw InputError(path.string() + ": no sensor_msgs/PointCloud2 topic " + config.topic +
                     (clouds.empty() ? " (the bag has none)" : "; it has " + clouds));
  open_for_reading(view_->bag, path);
  view_->view = std::make_unique<::rosbag::View>(view_->bag, ::rosbag::TopicQuery(config.topic));
  view_->next = view_->view->begin();
}

BagCloudReader::~BagCloudReader() = default;

std::uint64_t BagCloudReader::size() const { return view_->view->size(); }

double BagCloudReader::intensity_scale() const {
  return view_->config.intensity_scale.value_or(1.0);
}

bool BagCloudReader::next(sensor::Revolution& revolution) {
  if (view_->next == view_->view->end()) return false;
  const auto cloud = view_->next->instantiate<sensor_msgs::PointCloud2>();
  if (!cloud) view_->fail("not a sensor_msgs/PointCloud2");
  revolution = view_->convert(*cloud);
  const double stamp_s = cloud->header.stamp.toSec();
  if (view_->previous_stamp_s) {
    const double gap_s = stamp_s - *view_->previous_stamp_s;
    revolution.segment_start = gap_s < 0.0 || gap_s > view_->config.segment_gap_s;
  }
  view_->previous_stamp_s = stamp_s;
  revolution.index = view_->index++;
  ++view_->next;
  return true;
}

sensor::Revolution BagCloudReader::View::convert(const sensor_msgs::PointCloud2& cloud) {
  FieldReader x, y, z, intensity, ring, time;
  for (const auto& field : cloud.fields) {
    if (field.count != 1) continue;  // arrays are nothing zenea reads
    if (record_scalar(field.datatype).size == 0)
      fail("field " + field.name + " has the unknown datatype " + std::to_string(field.datatype));
    const std::string& name = field.name;
    const bool intensity_name = name == "intensity" || name == "i" || name == "reflectance";
    FieldReader* reader = name == "x"                    ? &x
                          : name == "y"                  ? &y
                          : name == "z"                  ? &z
                          : intensity_name && !intensity ? &intensity
                          : name == "ring"               ? &ring
                          : name == "time"               ? &time
                                                         : nullptr;
    if (reader == nullptr) continue;
    *reader = FieldReader(field, cloud.is_bigendian);
    if (reader->end() > cloud.point_step)
      fail("field " + field.name + " ends at byte " + std::to_string(reader->end()) +
           ", past point_step " + std::to_string(cloud.point_step));
  }
  if (!x || !y || !z) fail("no x, y and z fields");
  const std::uint64_t points = std::uint64_t{cloud.width} * cloud.height;
  if (cloud.row_step < std::uint64_t{cloud.width} * cloud.point_step ||
      cloud.data.size() < std::uint64_t{cloud.row_step} * cloud.height)
    fail(std::to_string(cloud.width) + " x " + std::to_string(cloud.height) + " points of " +
         std::to_string(cloud.point_step) + " bytes (rows of " + std::to_string(cloud.row_step) +
         ") need more than the " + std::to_string(cloud.data.size()) + " data bytes");

  sensor::Revolution revolution;
  const double stamp_s = cloud.header.stamp.toSec();
  revolution.points.reserve(points);
  for (std::uint32_t row = 0; row < cloud.height; ++row) {
    const std::uint8_t* record = cloud.data.data() + std::size_t{row} * cloud.row_step;
    for (std::uint32_t column = 0; column < cloud.width; ++column, record += cloud.point_step) {
      sensor::Point p;
      p.x_m = static_cast<float>(x.read(record));
      p.y_m = static_cast<float>(y.read(record));
      p.z_m = static_cast<float>(z.read(record));
      if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) || !std::isfinite(p.z_m)) continue;
      if (intensity) p.intensity = static_cast<float>(intensity.read(record));
      if (ring) {
        const double r = ring.read(record);
        if (r >= 0 && r < sensor::kUnknownLaser) p.ring = static_cast<std::uint16_t>(r);
      }
      p.stamp_s = stamp_s + (time ? time.read(record) : 0.0);
      revolution.points.push_back(p);
    }
  }
  if (!config.intensity_scale) {
    const bool unit_range = std::all_of(
        revolution.points.begin(), revolution.points.end(),
        [](const sensor::Point& p) { return p.intensity >= 0.0f && p.intensity <= 1.0f; });
    config.intensity_scale = unit_range && !revolution.points.empty() ? 255.0 : 1.0;
  }
  const auto scale = static_cast<float>(*config.intensity_scale);
  for (sensor::Point& p : revolution.points) p.intensity *= scale;
  const auto [first, last] = std::minmax_element(
      revolution.points.begin(), revolution.points.end(),
      [](const sensor::Point& a, const sensor::Point& b) { return a.stamp_s < b.stamp_s; });
  const bool none = revolution.points.empty();
  revolution.start_stamp_s = none ? stamp_s : first->stamp_s;
  revolution.end_stamp_s = none ? stamp_s : last->stamp_s;
  return revolution;
}

}  // namespace zenea::rosbag
