#include "scenes/ply_limits.hpp"

#include <assimp/ParsingUtils.h>
#include <assimp/fast_atof.h>

#include <charconv>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "sensor_model/errors.hpp"

namespace zenea::scenes {
namespace {

constexpr std::size_t kMaxPlyHeaderBytes = 1 << 20;

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyScalar {
  int bytes = 0;  // 0: not a PLY type
  bool integer = false, is_signed = false;
};

// The PLY types assimp knows, by both their old and their sized names.
PlyScalar ply_scalar_type(const std::string& name) {
  if (name == "char" || name == "int8") return {1, true, true};
  if (name == "uchar" || name == "uint8") return {1, true, false};
  if (name == "short" || name == "int16") return {2, true, true};
  if (name == "ushort" || name == "uint16") return {2, true, false};
  if (name == "int" || name == "int32") return {4, true, true};
  if (name == "uint" || name == "uint32") return {4, true, false};
  if (name == "float" || name == "float32") return {4, false, true};
  if (name == "double" || name == "float64") return {8, false, true};
  return {};
}

// What assimp's fast_atoreal_move throws at a value that is no number (assimp gives up on the
// file there); its own DeadlyImportError is not exported by the shared library.
struct UnparsableValue {
  template <typename... Text>
  explicit UnparsableValue(Text&&... /*message*/) {}
};

struct PlyProperty {
  PlyScalar value;
  bool list = false;
  PlyScalar count;  // of a list
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  bool has_list() const {
    for (const auto& p : properties)
      if (p.list) return true;
    return false;
  }
  std::uint64_t fixed_bytes() const {  // binary, without lists
    std::uint64_t bytes = 0;
    for (const auto& p : properties) bytes += std::uint64_t(p.value.bytes);
    return bytes;
  }
};

/// Reads a PLY file as assimp 5.2's PLY importer does (its IOStreamBuffer::getNextLine and
/// PLY::PropertyInstance::ParseInstance): the same lines, the same values, so that a count it
/// would trust is a count checked here.
class PlyChecker {
 public:
  explicit PlyChecker(const std::filesystem::path& path)
      : name_(path.string()), in_(path, std::ios::binary) {
    in_.seekg(0, std::ios::end);
    file_bytes_ = std::uint64_t(in_.tellg());
    in_.seekg(0);
  }

  void check() {
    std::string line;
    if (!next_line(line) || line.size() < 3 || (line[0] != 'p' && line[0] != 'P') ||
        (line[1] != 'l' && line[1] != 'L') || (line[2] != 'y' && line[2] != 'Y'))
      return;  // not PLY: assimp refuses it itself
    read_header();
    for (const PlyElement& element : elements_) {
      if (element.count > 0 && element.properties.empty())
        fail("element '" + element.name + "' has " + std::to_string(element.count) +
             " instances but no properties");
      if (format_ == PlyFormat::kAscii) {
        check_ascii(element);
      } else {
        check_binary(element);
      }
    }
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError("scene file " + name_ + ": PLY " + what);
  }

  int get() {
    const int c = in_.get();
    if (c != std::char_traits<char>::eof()) ++offset_;
    return c;
  }
  int peek() { return in_.peek(); }

  // IOStreamBuffer::getNextLine: a line end (\r \n \0 \f) where the line should start skips
  // to the next \n; the line runs to the next line end, which it consumes. The line is copied
  // over the start of the previous ones (assimp parses past a short line into their rest).
  bool next_line(std::string& line) {
    const auto eof = std::char_traits<char>::eof();
    if (peek() == eof) return false;
    if (Assimp::IsLineEnd(char(peek()))) {
      for (int c = get(); c != '\n'; c = get())
        if (c == eof) return false;
      if (peek() == eof) return false;
    }
    line.clear();
    while (peek() != eof && !Assimp::IsLineEnd(char(peek()))) line.push_back(char(get()));
    get();  // the line end (or nothing at the end of the file)
    if (stale_.size() < line.size() + 2) stale_.resize(line.size() + 2, '\0');
    stale_.replace(0, line.size(), line);
    stale_[line.size()] = '\n';
    return true;
  }

  // Assimp's TokenMatch: the token at the start of the line, then a space or the line's end.
  static bool starts_with_token(const std::string& line, const std::string& token) {
    return line.compare(0, token.size(), token) == 0 &&
           (line.size() == token.size() || line[token.size()] == ' ' || line[token.size()] == '\t');
  }

  // The format line is the second (else assimp refuses the file); the header ends at
  // end_header. Properties count for the element above them (assimp reads only those right
  // under it: a superset is checked here).
  void read_header() {
    std::string line;
    if (!next_line(line)) fail("no format line");
    const std::size_t first = line.find_first_not_of(" \t");
    std::istringstream format_words(first == std::string::npos ? "" : line.substr(first));
    std::string key, format;
    format_words >> key >> format;
    if (key != "format") fail("the second line is not the format line");
    if (format == "ascii") {
      format_ = PlyFormat::kAscii;
    } else if (format == "binary_little_endian") {
      format_ = PlyFormat::kBinaryLittleEndian;
    } else if (format == "binary_big_endian") {
      format_ = PlyFormat::kBinaryBigEndian;
    } else {
      fail("unknown format '" + format + "'");
    }
    stale_.clear();  // assimp reads the rest into a buffer of its own
    for (int line_no = 3;; ++line_no) {
      if (!next_line(line)) fail("header has no end_header line");
      if (offset_ > kMaxPlyHeaderBytes)
        fail("header longer than " + std::to_string(kMaxPlyHeaderBytes) + " bytes");
      const std::string where = "header line " + std::to_string(line_no) + ": ";
      std::istringstream words(line);
      words >> key;
      if (starts_with_token(line, "end_header")) break;
      if (starts_with_token(line, "element")) {
        PlyElement element;
        std::string count;
        words >> element.name >> count;
        const auto [end, error] =
            std::from_chars(count.data(), count.data() + count.size(), element.count);
        if (element.name.empty() || error != std::errc() || end != count.data() + count.size())
          fail(where + "malformed element line (element NAME COUNT)");
        elements_.push_back(std::move(element));
      } else if (key == "property") {
        if (elements_.empty()) fail(where + "a property before any element");
        elements_.back().properties.push_back(read_property(words, where));
      }
    }
  }

  PlyProperty read_property(std::istringstream& words, const std::string& where) const {
    std::string type;
    words >> type;
    PlyProperty property;
    if (type == "list") {
      std::string count_type;
      words >> count_type >> type;
      property.list = true;
      property.count = ply_scalar_type(count_type);
      if (!property.count.integer)
        fail(where + "list count type '" + count_type + "' is not an integer type");
    }
    property.value = ply_scalar_type(type);
    if (property.value.bytes == 0) fail(where + "unknown property type '" + type + "'");
    return property;
  }

  // ASCII: an instance is a line (assimp reads as many lines as the header announces, past
  // the end of the file too), whose lists assimp sizes by their counts before reading them.
  void check_ascii(const PlyElement& element) {
    const bool lists = element.has_list();
    std::string line;
    for (std::uint64_t i = 0; i < element.count; ++i) {
      if (!next_line(line))
        fail("element '" + element.name + "': the header announces " +
             std::to_string(element.count) + " instances, the file ends after " +
             std::to_string(i) + " (truncated or corrupt)");
      if (!lists) continue;
      try {
        check_ascii_lists(element, i);
      } catch (const UnparsableValue&) {
        return;  // a value assimp cannot parse: it stops reading the file there
      }
    }
  }

  // PropertyInstance::ParseInstance on the line as assimp holds it.
  void check_ascii_lists(const PlyElement& element, std::uint64_t instance) const {
    const char* cursor = stale_.c_str();
    for (const auto& property : element.properties) {
      if (!Assimp::SkipSpaces(&cursor)) return;  // at the line's end: assimp takes defaults
      if (property.list) {
        const unsigned items = parse_count(cursor, property.count);
        // Each item needs a character and a separator before the line ends.
        std::size_t room = 0;
        while (!Assimp::IsLineEnd(cursor[room])) ++room;
        if (items > (room + 1) / 2)
          fail("element '" + element.name + "' " + std::to_string(instance) + ": a list of " +
               std::to_string(items) + " items in " + std::to_string(room) +
               " characters (corrupt)");
        for (unsigned k = 0; k < items; ++k) {
          if (!Assimp::SkipSpaces(&cursor)) return;
          parse_value(cursor, property.value);
        }
      } else {
        parse_value(cursor, property.value);
      }
      Assimp::SkipSpacesAndLineEnd(&cursor);
    }
  }

  // PropertyInstance::ParseValue, then ConvertTo<unsigned int> for a list's count.
  static unsigned parse_count(const char*& cursor, const PlyScalar& type) {
    if (type.is_signed) return unsigned(Assimp::strtol10(cursor, &cursor));
    return Assimp::strtoul10(cursor, &cursor);
  }
  static void parse_value(const char*& cursor, const PlyScalar& type) {
    if (type.integer) {
      parse_count(cursor, type);
    } else if (type.bytes == 8) {
      double value = 0.0;
      cursor = Assimp::fast_atoreal_move<double, UnparsableValue>(cursor, value);
    } else {
      ai_real value = 0.0f;
      cursor = Assimp::fast_atoreal_move<ai_real, UnparsableValue>(cursor, value);
    }
  }

  // Binary: each instance's bytes, a list's count read to find its length.
  void check_binary(const PlyElement& element) {
    const auto remaining = [&] { return file_bytes_ - offset_; };
    if (!element.has_list()) {
      const std::uint64_t bytes = element.fixed_bytes();
      if (element.count > remaining() / bytes)
        fail("element '" + element.name + "': the header announces " +
             std::to_string(element.count) + " instances of " + std::to_string(bytes) + " bytes, " +
             std::to_string(remaining()) + " bytes follow (truncated or corrupt)");
      skip(element.count * bytes);
      return;
    }
    for (std::uint64_t i = 0; i < element.count; ++i) {
      for (const auto& property : element.properties) {
        std::uint64_t bytes = std::uint64_t(property.value.bytes);
        if (property.list) {
          const std::int64_t items = read_count(property.count, element, i);
          if (items < 0 || std::uint64_t(items) > remaining() / bytes)
            fail("element '" + element.name + "' " + std::to_string(i) + ": a list of " +
                 std::to_string(items) + " items, " + std::to_string(remaining()) +
                 " bytes follow (corrupt)");
          bytes *= std::uint64_t(items);
        }
        if (bytes > remaining())
          fail("element '" + element.name + "': the file ends inside instance " +
               std::to_string(i) + " of " + std::to_string(element.count));
        skip(bytes);
      }
    }
  }

  void skip(std::uint64_t bytes) {
    in_.seekg(std::streamoff(bytes), std::ios::cur);
    offset_ += bytes;
  }

  std::int64_t read_count(const PlyScalar& type, const PlyElement& element, std::uint64_t i) {
    if (std::uint64_t(type.bytes) > file_bytes_ - offset_)
      fail("element '" + element.name + "': the file ends inside instance " + std::to_string(i) +
           " of " + std::to_string(element.count));
    std::uint64_t value = 0;
    for (int b = 0; b < type.bytes; ++b) {
      const auto byte = std::uint64_t(std::uint8_t(get()));
      value = format_ == PlyFormat::kBinaryBigEndian ? (value << 8) | byte : value | byte << 8 * b;
    }
    const std::uint64_t sign_bit = std::uint64_t(1) << (8 * type.bytes - 1);
    if (type.is_signed && (value & sign_bit) != 0) return -1;  // negative: 4 billion to assimp
    return std::int64_t(value);
  }

  std::string name_;
  std::ifstream in_;
  std::uint64_t file_bytes_ = 0, offset_ = 0;
  std::string stale_;  // assimp's line buffer: the last line over the rest of longer ones
  PlyFormat format_ = PlyFormat::kAscii;
  std::vector<PlyElement> elements_;
};

}  // namespace

void check_ply_limits(const std::filesystem::path& path) { PlyChecker(path).check(); }

}  // namespace zenea::scenes
