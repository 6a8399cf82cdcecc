#include "sensor_model/point_cloud_io.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <string>

#include "sensor_model/atomic_file.hpp"
#include "sensor_model/errors.hpp"

namespace zenea::sensor {
namespace {

static_assert(std::endian::native == std::endian::little, "binary writers assume little-endian");

template <typename T>
void put(std::ostream& out, T value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

std::string read_all(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

enum class Role { kNone, kX, kY, kZ, kIntensity, kRing, kLaser, kStamp };

Role role_of(const std::string& name) {
  if (name == "x") return Role::kX;
  if (name == "y") return Role::kY;
  if (name == "z") return Role::kZ;
  if (name == "intensity" || name == "scalar_intensity" || name == "scalar_Intensity" ||
      name == "reflectance")
    return Role::kIntensity;
  if (name == "ring") return Role::kRing;
  if (name == "laser") return Role::kLaser;
  if (name == "stamp" || name == "time" || name == "timestamp") return Role::kStamp;
  return Role::kNone;
}

struct Field {
  Role role = Role::kNone;
  RecordScalar scalar;
  std::size_t count = 1;
  std::size_t offset = 0;  // bytes into a binary record
};

/// Stores `v` in the point's field; false for a ring or laser number no uint16 holds.
bool assign(Point& p, Role role, double v) {
  const bool id_in_range = v >= 0.0 && v <= 65535.0;  // false for NaN too
  switch (role) {
    case Role::kX:
      p.x_m = static_cast<float>(v);
      break;
    case Role::kY:
      p.y_m = static_cast<float>(v);
      break;
    case Role::kZ:
      p.z_m = static_cast<float>(v);
      break;
    case Role::kIntensity:
      p.intensity = static_cast<float>(v);
      break;
    case Role::kRing:
      if (!id_in_range) return false;
      p.ring = static_cast<std::uint16_t>(v);
      break;
    case Role::kLaser:
      if (!id_in_range) return false;
      p.laser = static_cast<std::uint16_t>(v);
      break;
    case Role::kStamp:
      p.stamp_s = v;
      break;
    case Role::kNone:
      break;
  }
  return true;
}

[[noreturn]] void throw_bad_id(const std::string& name, std::size_t i, double v) {
  throw InputError(name + ": point " + std::to_string(i) + ": ring or laser " + std::to_string(v) +
                   " is not a number from 0 to 65535");
}

void require_xyz(const std::vector<Field>& fields, const std::string& where) {
  for (Role r : {Role::kX, Role::kY, Role::kZ}) {
    if (std::none_of(fields.begin(), fields.end(), [&](const Field& f) { return f.role == r; }))
      throw InputError(where + ": no x, y and z fields");
  }
}

// Reads `n` records of `fields` from text (whitespace separated) or binary data.
std::vector<Point> read_records(const std::string& data, std::size_t start, std::size_t n,
                                const std::vector<Field>& fields, bool ascii, bool swap,
                                const std::string& name, double time_offset_s = 0.0) {
  // The header's count against what the file can hold, before anything is allocated for it:
  // a binary record takes `record` bytes, a text one at least a character and a separator per
  // value.
  const std::size_t available = data.size() - std::min(data.size(), start);
  std::size_t record = 0, values = 0;
  for (const Field& f : fields) {
    record += f.scalar.size * f.count;
    values += f.count;
  }
  const std::size_t least_bytes = ascii ? 2 * values - 1 : record;
  if (n > 0 && (least_bytes == 0 || (available + (ascii ? 1 : 0)) / least_bytes < n))
    throw InputError(name + ": truncated: " + std::to_string(n) + " points of " +
                     (ascii ? "at least " + std::to_string(least_bytes) + " characters"
                            : std::to_string(record) + " bytes") +
                     " (the header's count) need more than the " + std::to_string(available) +
                     " bytes after the header at byte offset " + std::to_string(start));
  std::vector<Point> points(n);
  if (ascii) {
    std::istringstream in(data.substr(start));
    for (std::size_t i = 0; i < n; ++i) {
      for (const Field& f : fields) {
        for (std::size_t c = 0; c < f.count; ++c) {
          double v = 0;
          if (!(in >> v))
            throw InputError(name + ": point " + std::to_string(i) + " of " + std::to_string(n) +
                             ": missing or non-numeric value");
          if (c == 0 && !assign(points[i], f.role, v)) throw_bad_id(name, i, v);
        }
      }
      points[i].stamp_s += time_offset_s;
    }
    return points;
  }
  const char* base = data.data() + start;
  for (std::size_t i = 0; i < n; ++i) {
    const char* rec = base + i * record;
    for (const Field& f : fields) {
      if (f.role == Role::kNone) continue;
      const double v = load_record_scalar(rec + f.offset, f.scalar, swap);
      if (!assign(points[i], f.role, v)) throw_bad_id(name, i, v);
    }
    points[i].stamp_s += time_offset_s;
  }
  return points;
}

RecordScalar ply_scalar(const std::string& type, const std::string& where) {
  static const std::pair<const char*, RecordScalar> kTypes[] = {
      {"char", {'i', 1}},  {"int8", {'i', 1}},    {"uchar", {'u', 1}},  {"uint8", {'u', 1}},
      {"short", {'i', 2}}, {"int16", {'i', 2}},   {"ushort", {'u', 2}}, {"uint16", {'u', 2}},
      {"int", {'i', 4}},   {"int32", {'i', 4}},   {"uint", {'u', 4}},   {"uint32", {'u', 4}},
      {"float", {'f', 4}}, {"float32", {'f', 4}}, {"double", {'f', 8}}, {"float64", {'f', 8}}};
  for (const auto& [n, s] : kTypes)
    if (type == n) return s;
  throw InputError(where + ": unknown PLY property type '" + type + "'");
}

}  // namespace

CloudFormat parse_cloud_format(std::string_view name) {
  if (name == "ply") return CloudFormat::kPly;
  if (name == "pcd") return CloudFormat::kPcd;
  if (name == "kitti") return CloudFormat::kKitti;
  if (name == "csv") return CloudFormat::kCsv;
  throw ConfigError("format: must be one of ply, pcd, kitti, csv; got '" + std::string(name) + "'");
}

std::string_view file_extension(CloudFormat format) {
  switch (format) {
    case CloudFormat::kPly:
      return ".ply";
    case CloudFormat::kPcd:
      return ".pcd";
    case CloudFormat::kKitti:
      return ".bin";
    case CloudFormat::kCsv:
      return ".csv";
  }
  return "";
}

namespace {

PointSource source_of(const std::vector<Point>& points) {
  return [&points](const std::function<void(const Point&)>& emit) {
    for (const Point& p : points) emit(p);
  };
}

// Every point the source gives, counted against the header's count.
void emit_checked(std::size_t count, const PointSource& source, const std::filesystem::path& path,
                  const std::function<void(const Point&)>& put_point) {
  std::size_t emitted = 0;
  source([&](const Point& p) {
    ++emitted;
    put_point(p);
  });
  if (emitted != count)
    throw std::logic_error(path.string() + ": " + std::to_string(emitted) +
                           " points written, the header says " + std::to_string(count));
}

}  // namespace

void write_ply(const std::vector<Point>& points, const std::filesystem::path& path,
               const CloudContent& content) {
  write_ply(points.size(), source_of(points), path, content);
}

void write_ply(std::size_t count, const PointSource& source, const std::filesystem::path& path,
               const CloudContent& content) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "ply\nformat binary_little_endian 1.0\ncomment zenea: " << content.frame << ", metres"
        << (content.ring_and_stamp ? ", stamp in seconds" : "") << "\nelement vertex " << count
        << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n";
    if (content.ring_and_stamp) out << "property uint16 ring\nproperty double stamp\n";
    out << "end_header\n";
    emit_checked(count, source, path, [&](const Point& p) {
      put(out, p.x_m);
      put(out, p.y_m);
      put(out, p.z_m);
      put(out, p.intensity);
      if (!content.ring_and_stamp) return;
      put(out, p.ring);
      put(out, p.stamp_s);
    });
  });
}

void write_pcd(const std::vector<Point>& points, const std::filesystem::path& path,
               double time_origin_s, const CloudContent& content) {
  write_pcd(points.size(), source_of(points), path, time_origin_s, content);
}

void write_pcd(std::size_t count, const PointSource& source, const std::filesystem::path& path,
               double time_origin_s, const CloudContent& content) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "# .PCD v0.7 - Point Cloud Data file format\n# zenea: " << content.frame << ", metres\n";
    if (content.ring_and_stamp) {
      std::ostringstream origin;
      origin << std::setprecision(17) << time_origin_s;
      out << "# time_origin_s " << origin.str()
          << "\nVERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\n"
             "TYPE F F F F U F\nCOUNT 1 1 1 1 1 1\n";
    } else {
      out << "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n";
    }
    out << "WIDTH " << count << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << count
        << "\nDATA binary\n";
    emit_checked(count, source, path, [&](const Point& p) {
      put(out, p.x_m);
      put(out, p.y_m);
      put(out, p.z_m);
      put(out, p.intensity);
      if (!content.ring_and_stamp) return;
      put(out, p.ring);
      put(out, static_cast<float>(p.stamp_s - time_origin_s));
    });
  });
}

void write_kitti_bin(const std::vector<Point>& points, const std::filesystem::path& path) {
  write_file_atomically(path, [&](std::ostream& out) {
    for (const Point& p : points) {
      put(out, p.x_m);
      put(out, p.y_m);
      put(out, p.z_m);
      put(out, p.intensity / 255.0f);  // KITTI reflectance is 0..1
    }
  });
}

void write_csv(const std::vector<Point>& points, const std::filesystem::path& path) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "x_m,y_m,z_m,intensity,ring,laser,return_index,stamp_s\n" << std::setprecision(9);
    for (const Point& p : points) {
      out << p.x_m << ',' << p.y_m << ',' << p.z_m << ',' << p.intensity << ',' << p.ring << ','
          << p.laser << ',' << int{p.return_index} << ',' << std::setprecision(17) << p.stamp_s
          << std::setprecision(9) << '\n';
    }
  });
}

void write_point_cloud(const std::vector<Point>& points, const std::filesystem::path& path,
                       CloudFormat format) {
  switch (format) {
    case CloudFormat::kPly:
      return write_ply(points, path);
    case CloudFormat::kPcd: {
      double origin = 0.0;
      if (!points.empty())
        origin = std::min_element(points.begin(), points.end(), [](const Point& a, const Point& b) {
                   return a.stamp_s < b.stamp_s;
                 })->stamp_s;
      return write_pcd(points, path, origin);
    }
    case CloudFormat::kKitti:
      return write_kitti_bin(points, path);
    case CloudFormat::kCsv:
      return write_csv(points, path);
  }
}

std::vector<Point> read_ply(const std::filesystem::path& path) {
  const std::string name = path.string();
  const std::string data = read_all(path);
  const std::size_t end = data.find("end_header");
  if (data.rfind("ply", 0) != 0 || end == std::string::npos)
    throw InputError(name + ": not a PLY file (no 'ply' magic or no end_header)");
  const std::size_t body = data.find('\n', end);
  if (body == std::string::npos) throw InputError(name + ": header not terminated by a newline");

  std::istringstream header(data.substr(0, end));
  std::string line, format;
  std::size_t line_no = 0, skip_lines = 0, vertices = 0;
  std::vector<std::pair<std::size_t, std::size_t>> before;  // preceding elements: count, bytes
  bool in_vertex = false, seen_vertex = false;
  std::vector<Field> fields;
  std::size_t offset = 0;
  while (std::getline(header, line)) {
    ++line_no;
    const std::string where = name + ": header line " + std::to_string(line_no);
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "format") {
      words >> format;
    } else if (key == "element") {
      std::string element;
      std::size_t count = 0;
      if (!(words >> element >> count)) throw InputError(where + ": malformed element line");
      if (seen_vertex && !in_vertex) break;  // elements after the vertices are not read
      in_vertex = element == "vertex";
      if (in_vertex) {
        seen_vertex = true;
        vertices = count;
      } else if (!seen_vertex) {
        skip_lines += count;
        before.emplace_back(count, 0);
      }
    } else if (key == "property") {
      std::string type, prop;
      words >> type;
      if (type == "list") {
        if (in_vertex || !seen_vertex)
          throw InputError(where +
                           ": list properties before or in the vertex element are not supported");
        continue;
      }
      words >> prop;
      if (in_vertex) {
        Field f{role_of(prop), ply_scalar(type, where), 1, offset};
        offset += f.scalar.size;
        fields.push_back(f);
      } else if (!seen_vertex && !before.empty()) {
        before.back().second += ply_scalar(type, where).size;
      }
    }
  }
  if (!seen_vertex) throw InputError(name + ": no vertex element");
  require_xyz(fields, name);
  const bool ascii = format == "ascii";
  if (!ascii && format != "binary_little_endian" && format != "binary_big_endian")
    throw InputError(name + ": unknown PLY format '" + format + "'");
  std::size_t start = body + 1;
  const auto truncated_before_vertices = [&] {
    return InputError(name + ": truncated: the elements before the vertices need more than the " +
                      std::to_string(data.size() - std::min(data.size(), body + 1)) +
                      " bytes after the header");
  };
  if (ascii) {
    for (std::size_t i = 0; i < skip_lines; ++i) {
      start = data.find('\n', start);
      if (start == std::string::npos) throw truncated_before_vertices();
      ++start;
    }
  } else {
    for (const auto& [count, bytes] : before) {
      if (bytes > 0 && (data.size() - std::min(data.size(), start)) / bytes < count)
        throw truncated_before_vertices();
      start += count * bytes;
    }
  }
  return read_records(data, start, vertices, fields, ascii, format == "binary_big_endian", name);
}

namespace {
std::size_t parse_count(const std::string& word, const std::string& where) {
  std::size_t value = 0;
  std::istringstream in(word);
  if (!(in >> value) || !in.eof()) throw InputError(where + ": '" + word + "' is not a count");
  return value;
}

}  // namespace

std::vector<Point> read_pcd(const std::filesystem::path& path) {
  const std::string name = path.string();
  const std::string data = read_all(path);
  std::vector<std::string> names;
  std::vector<RecordScalar> scalars;
  std::vector<std::size_t> counts;
  std::size_t points = 0, pos = 0, line_no = 0;
  std::string encoding;
  double time_origin_s = 0.0;
  while (encoding.empty()) {
    const std::size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) throw InputError(name + ": no DATA line in the PCD header");
    const std::string line = data.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::string where = name + ": header line " + std::to_string(line_no);
    std::istringstream words(line);
    std::string key, word;
    words >> key;
    if (key == "#") {
      if (words >> word && word == "time_origin_s") words >> time_origin_s;
    } else if (key == "FIELDS") {
      while (words >> word) names.push_back(word);
    } else if (key == "SIZE") {
      for (std::size_t i = 0; words >> word; ++i) {
        if (i >= scalars.size()) scalars.resize(i + 1);
        scalars[i].size = parse_count(word, where);
      }
    } else if (key == "TYPE") {
      for (std::size_t i = 0; words >> word; ++i) {
        if (i >= scalars.size()) scalars.resize(i + 1);
        scalars[i].kind = static_cast<char>(std::tolower(word[0]));
      }
    } else if (key == "COUNT") {
      while (words >> word) counts.push_back(parse_count(word, where));
    } else if (key == "POINTS") {
      if (!(words >> points)) throw InputError(where + ": malformed POINTS");
    } else if (key == "DATA") {
      words >> encoding;
      if (encoding.empty()) throw InputError(where + ": DATA without an encoding");
    }
  }
  if (encoding != "ascii" && encoding != "binary")
    throw InputError(name + ": DATA " + encoding + " is not supported (ascii or binary only)");
  if (scalars.size() != names.size())
    throw InputError(name + ": FIELDS has " + std::to_string(names.size()) +
                     " entries but SIZE/TYPE " + std::to_string(scalars.size()));
  std::vector<Field> fields;
  std::size_t offset = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const RecordScalar s = scalars[i];
    const bool valid = (s.kind == 'f' && (s.size == 4 || s.size == 8)) ||
                       ((s.kind == 'i' || s.kind == 'u') &&
                        (s.size == 1 || s.size == 2 || s.size == 4 || s.size == 8));
    if (!valid) throw InputError(name + ": field '" + names[i] + "' has an invalid TYPE/SIZE");
    const std::size_t count = i < counts.size() ? counts[i] : 1;
    constexpr std::size_t kMaxCount = 1 << 16;  // keeps the record size far from overflowing
    if (count == 0 || count > kMaxCount)
      throw InputError(name + ": field '" + names[i] + "' has COUNT " + std::to_string(count) +
                       " (expected 1 to " + std::to_string(kMaxCount) + ")");
    fields.push_back({role_of(names[i]), s, count, offset});
    offset += s.size * count;
  }
  require_xyz(fields, name);
  for (const Field& f : fields)
    if (f.role != Role::kNone && f.count != 1)
      throw InputError(name + ": field with COUNT " + std::to_string(f.count) +
                       " (x y z intensity ring time laser need 1)");
  return read_records(data, pos, points, fields, encoding == "ascii", false, name, time_origin_s);
}

std::vector<Point> read_kitti_bin(const std::filesystem::path& path) {
  const std::string data = read_all(path);
  if (data.size() % 16 != 0)
    throw InputError(path.string() + ": size " + std::to_string(data.size()) +
                     " is not a multiple of 16 bytes (float32 x, y, z, intensity)");
  std::vector<Point> points(data.size() / 16);
  for (std::size_t i = 0; i < points.size(); ++i) {
    float v[4];
    std::memcpy(v, data.data() + 16 * i, 16);
    points[i].x_m = v[0];
    points[i].y_m = v[1];
    points[i].z_m = v[2];
    points[i].intensity = v[3] * 255.0f;
  }
  return points;
}

std::vector<Point> read_point_cloud(const std::filesystem::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".ply") return read_ply(path);
  if (ext == ".pcd") return read_pcd(path);
  if (ext == ".bin") return read_kitti_bin(path);
  throw InputError(path.string() + ": unknown point cloud extension (expected .ply, .pcd, .bin)");
}

double load_record_scalar(const char* p, RecordScalar s, bool swap) {
  char b[8];
  std::memcpy(b, p, s.size);
  if (swap) std::reverse(b, b + s.size);
  auto as = [&](auto v) {
    std::memcpy(&v, b, sizeof(v));
    return static_cast<double>(v);
  };
  if (s.kind == 'f') return s.size == 4 ? as(float{}) : as(double{});
  if (s.kind == 'i') {
    switch (s.size) {
      case 1:
        return as(std::int8_t{});
      case 2:
        return as(std::int16_t{});
      case 4:
        return as(std::int32_t{});
      default:
        return as(std::int64_t{});
    }
  }
  switch (s.size) {
    case 1:
      return as(std::uint8_t{});
    case 2:
      return as(std::uint16_t{});
    case 4:
      return as(std::uint32_t{});
    default:
      return as(std::uint64_t{});
  }
}

}  // namespace zenea::sensor
