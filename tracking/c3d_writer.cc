#include "tracking/c3d_writer.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "util/error.h"

#ifndef YUBI_VERSION
#define YUBI_VERSION "unknown"
#endif

namespace yubi {
namespace {

// Layout constants of the C3D User Guide.
constexpr size_t kBlockBytes = 512;
constexpr uint8_t kParameterStartBlock = 2;  // the header is block 1
constexpr uint8_t kDataFormatKey = 0x50;     // 'P': 3-D points with analog samples
constexpr uint8_t kIntelProcessor = 84;      // little-endian integers, IEEE floats
constexpr uint16_t kEventLabelKey = 0x3039;  // header word 150: 4-character event labels
constexpr uint32_t kMaxShortFrames = 0xFFFF;
constexpr int kMaxArrayCount = 255;       // dimensions are unsigned bytes
constexpr int kMaxParameterBlocks = 255;  // the block count is one byte
// The integer-format range the guide derives POINT:SCALE from, so the file could be converted.
constexpr float kIntegerRange = 32000.0f;
constexpr int kResidualMax = 255;  // the residual has the low byte of the 4th word
// Below this |POINT:SCALE| (mm) residual resolution gains nothing for optical markers.
constexpr float kMinScale = 1e-3f;

enum class ParamType : int8_t { kChar = -1, kInt16 = 2, kFloat = 4 };

void PutU8(std::vector<uint8_t>& out, uint8_t v) { out.push_back(v); }

// All multi-byte values are written little-endian explicitly, so the file matches the Intel
// processor type whatever the host.
void PutU16(std::vector<uint8_t>& out, uint16_t v) {
  out.push_back(static_cast<uint8_t>(v & 0xFF));
  out.push_back(static_cast<uint8_t>(v >> 8));
}

void PutF32(std::vector<uint8_t>& out, float v) {
  const uint32_t bits = std::bit_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>((bits >> (8 * i)) & 0xFF));
}

// `word` is 1-based, as the spec numbers header words.
void SetU16(std::vector<uint8_t>& out, size_t word, uint16_t v) {
  out[2 * (word - 1)] = static_cast<uint8_t>(v & 0xFF);
  out[2 * (word - 1) + 1] = static_cast<uint8_t>(v >> 8);
}

void SetF32(std::vector<uint8_t>& out, size_t word, float v) {
  const uint32_t bits = std::bit_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i)
    out[2 * (word - 1) + i] = static_cast<uint8_t>((bits >> (8 * i)) & 0xFF);
}

// Builds the parameter section: group and parameter records, each pointing to the next.
class ParameterSection {
 public:
  int AddGroup(const std::string& name, const std::string& description) {
    const int id = ++group_count_;
    Record r = Begin(name, static_cast<int8_t>(-id));
    PutString(r.bytes, description);
    records_.push_back(std::move(r));
    return id;
  }

  // 16-bit integers; values are given as their unsigned bit pattern because frame counts and
  // frame numbers are read as unsigned by convention.
  void AddInt16(int group, const std::string& name, const std::string& description,
                const std::vector<uint32_t>& values, bool scalar) {
    Record r = Begin(name, static_cast<int8_t>(group));
    PutType(r.bytes, ParamType::kInt16, scalar, {static_cast<int>(values.size())});
    for (uint32_t v : values) PutU16(r.bytes, static_cast<uint16_t>(v));
    PutString(r.bytes, description);
    records_.push_back(std::move(r));
  }

  void AddFloat(int group, const std::string& name, const std::string& description, float value) {
    Record r = Begin(name, static_cast<int8_t>(group));
    PutType(r.bytes, ParamType::kFloat, true, {});
    PutF32(r.bytes, value);
    PutString(r.bytes, description);
    records_.push_back(std::move(r));
  }

  // One string: a 1-D character array of its length.
  void AddString(int group, const std::string& name, const std::string& description,
                 const std::string& value) {
    Record r = Begin(name, static_cast<int8_t>(group));
    PutType(r.bytes, ParamType::kChar, false, {static_cast<int>(value.size())});
    r.bytes.insert(r.bytes.end(), value.begin(), value.end());
    PutString(r.bytes, description);
    records_.push_back(std::move(r));
  }

  // Strings padded with spaces to `width`: a [width, count] character array (first dimension
  // varies fastest, as in FORTRAN).
  void AddStrings(int group, const std::string& name, const std::string& description,
                  const std::vector<std::string>& values, int width) {
    Record r = Begin(name, static_cast<int8_t>(group));
    PutType(r.bytes, ParamType::kChar, false, {width, static_cast<int>(values.size())});
    for (const std::string& v : values) {
      r.bytes.insert(r.bytes.end(), v.begin(), v.end());
      r.bytes.insert(r.bytes.end(), width - v.size(), ' ');
    }
    PutString(r.bytes, description);
    records_.push_back(std::move(r));
  }

  size_t RecordBytes() const {
    size_t n = 0;
    for (const Record& r : records_) n += r.bytes.size();
    return n;
  }

  // Blocks needed: the 4-byte section header, the records, and at least one empty (zero) record
  // after the last one, for readers that look for it instead of the zero offset.
  int Blocks() const {
    return static_cast<int>((4 + RecordBytes() + 2 + kBlockBytes - 1) / kBlockBytes);
  }

  std::vector<uint8_t> Serialize() const {
    const int blocks = Blocks();
    std::vector<uint8_t> out;
    out.reserve(blocks * kBlockBytes);
    // The first two bytes only matter in a stand-alone parameter file; the guide asks writers to
    // keep them as such a file would have them.
    PutU8(out, 1);
    PutU8(out, kDataFormatKey);
    PutU8(out, static_cast<uint8_t>(blocks));
    PutU8(out, kIntelProcessor);
    for (size_t i = 0; i < records_.size(); ++i) {
      std::vector<uint8_t> bytes = records_[i].bytes;
      // The offset counts from its own first byte to the next record; zero ends the section.
      const size_t at = 2 + records_[i].name_length;
      const uint16_t offset =
          i + 1 < records_.size() ? static_cast<uint16_t>(bytes.size() - at) : 0;
      bytes[at] = static_cast<uint8_t>(offset & 0xFF);
      bytes[at + 1] = static_cast<uint8_t>(offset >> 8);
      out.insert(out.end(), bytes.begin(), bytes.end());
    }
    out.resize(blocks * kBlockBytes, 0);
    return out;
  }

 private:
  struct Record {
    std::vector<uint8_t> bytes;
    size_t name_length = 0;
  };

  static Record Begin(const std::string& name, int8_t id) {
    Record r;
    r.name_length = name.size();
    r.bytes.reserve(4 + name.size());
    PutU8(r.bytes, static_cast<uint8_t>(name.size()));  // positive: not locked
    PutU8(r.bytes, static_cast<uint8_t>(id));
    r.bytes.insert(r.bytes.end(), name.begin(), name.end());
    PutU16(r.bytes, 0);  // offset to the next record, filled in by Serialize()
    return r;
  }

  static void PutType(std::vector<uint8_t>& out, ParamType type, bool scalar,
                      const std::vector<int>& dims) {
    PutU8(out, static_cast<uint8_t>(static_cast<int8_t>(type)));
    if (scalar) {
      PutU8(out, 0);
      return;
    }
    PutU8(out, static_cast<uint8_t>(dims.size()));
    for (int d : dims) PutU8(out, static_cast<uint8_t>(d));
  }

  static void PutString(std::vector<uint8_t>& out, const std::string& s) {
    PutU8(out, static_cast<uint8_t>(s.size()));
    out.insert(out.end(), s.begin(), s.end());
  }

  std::vector<Record> records_;
  int group_count_ = 0;
};

void CheckInput(const std::string& path, const C3dWriteOptions& options,
                const std::vector<std::vector<C3dPoint>>& frames) {
  auto fail = [&](const std::string& problem) { throw InputError(path + ": " + problem); };
  if (!std::isfinite(options.frame_rate) || options.frame_rate <= 0 ||
      !std::isfinite(static_cast<float>(options.frame_rate)))
    fail("C3D frame rate must be a positive number, got " + std::to_string(options.frame_rate));
  if (options.labels.empty()) fail("C3D export needs at least one point label");
  std::set<std::string> seen;
  for (const std::string& label : options.labels) {
    if (label.empty() || label.size() > static_cast<size_t>(kC3dLabelWidth))
      fail("C3D point label '" + label + "' must have 1 to " + std::to_string(kC3dLabelWidth) +
           " characters");
    // Labels are padded with spaces in the file, and tools match them as plain ASCII names.
    for (char c : label)
      if (c <= ' ' || c > '~')
        fail("C3D point label '" + label + "' must be printable ASCII without spaces");
    if (!seen.insert(label).second) fail("C3D point label '" + label + "' given twice");
  }
  if (!options.descriptions.empty() && options.descriptions.size() != options.labels.size())
    fail("C3D export has " + std::to_string(options.descriptions.size()) + " descriptions for " +
         std::to_string(options.labels.size()) + " labels");
  for (const std::string& d : options.descriptions) {
    if (d.size() > static_cast<size_t>(kC3dLabelWidth))
      fail("C3D point description '" + d + "' is longer than " + std::to_string(kC3dLabelWidth) +
           " bytes");
    for (char c : d)
      if (static_cast<unsigned char>(c) < ' ' || c == 0x7F)
        fail("C3D point description '" + d + "' has a control character");
  }
  if (frames.size() > 0xFFFFFFFFu) fail("too many frames for C3D");
  for (size_t f = 0; f < frames.size(); ++f) {
    if (frames[f].size() != options.labels.size())
      fail("frame " + std::to_string(f) + " has " + std::to_string(frames[f].size()) +
           " points, expected one per label (" + std::to_string(options.labels.size()) + ")");
    for (size_t p = 0; p < frames[f].size(); ++p) {
      const C3dPoint& pt = frames[f][p];
      if (!pt.valid) continue;
      if (!pt.pos.allFinite())
        fail("frame " + std::to_string(f) + " point " + options.labels[p] +
             ": non-finite position");
      if (!std::isfinite(pt.residual_mm) || pt.residual_mm < 0)
        fail("frame " + std::to_string(f) + " point " + options.labels[p] +
             ": residual must be finite and >= 0");
    }
  }
}

// |POINT:SCALE|: the guide asks for the largest coordinate / 32000 (so the data could be
// converted to the integer format) even for float files, where it only scales residuals; widened
// so that no residual overflows its byte.
float ScaleMagnitude(const std::vector<std::vector<C3dPoint>>& frames) {
  float max_coord = 0, max_residual = 0;
  for (const auto& frame : frames)
    for (const C3dPoint& pt : frame) {
      if (!pt.valid) continue;
      max_coord = std::max(max_coord, pt.pos.cwiseAbs().maxCoeff());
      max_residual = std::max(max_residual, pt.residual_mm);
    }
  return std::max({max_coord / kIntegerRange, max_residual / kResidualMax, kMinScale});
}

// The 4th word of a float point, whose integer value is: sign set = invalid (-1); else the high
// byte holds 7 camera bits and the low byte the residual in units of |POINT:SCALE| (0 meaning
// "not measured", so a measured point gets at least 1).
float ResidualWord(const C3dPoint& pt, float scale) {
  if (!pt.valid) return -1.0f;
  int residual = 0;
  if (pt.residual_mm > 0)
    residual = std::clamp(static_cast<int>(std::lround(pt.residual_mm / scale)), 1, kResidualMax);
  const int mask = pt.camera_mask & 0x7F;
  return static_cast<float>((mask << 8) | residual);
}

std::vector<std::string> Slice(const std::vector<std::string>& v, size_t begin, size_t end) {
  return std::vector<std::string>(v.begin() + begin, v.begin() + end);
}

ParameterSection BuildParameters(const C3dWriteOptions& options, uint32_t frame_count, float scale,
                                 uint32_t data_start) {
  const size_t points = options.labels.size();
  const uint32_t short_frames = std::min(frame_count, kMaxShortFrames);
  const float rate = static_cast<float>(options.frame_rate);
  std::vector<std::string> descriptions = options.descriptions;
  descriptions.resize(points);  // blank when none were given

  ParameterSection ps;
  const int point = ps.AddGroup("POINT", "3-D point parameters");
  ps.AddInt16(point, "USED", "Number of 3-D points per frame", {static_cast<uint32_t>(points)},
              true);
  ps.AddInt16(point, "FRAMES", "Number of frames (65535: see TRIAL / LONG_FRAMES)", {short_frames},
              true);
  if (frame_count > kMaxShortFrames)
    ps.AddFloat(point, "LONG_FRAMES", "Number of frames", static_cast<float>(frame_count));
  ps.AddInt16(point, "DATA_START", "First block of the 3-D data", {data_start}, true);
  ps.AddFloat(point, "SCALE", "Negative: float data; residual unit (mm)", -scale);
  ps.AddFloat(point, "RATE", "3-D frame rate (Hz)", rate);
  ps.AddString(point, "UNITS", "Coordinate units", "mm");
  // LABELS / DESCRIPTIONS hold at most 255 entries (one-byte dimension); more go to LABELS2, …
  for (size_t begin = 0, part = 1; begin < points; begin += kMaxArrayCount, ++part) {
    const size_t end = std::min(points, begin + kMaxArrayCount);
    const std::string suffix = part == 1 ? "" : std::to_string(part);
    ps.AddStrings(point, "LABELS" + suffix, "Point labels", Slice(options.labels, begin, end),
                  kC3dLabelWidth);
    ps.AddStrings(point, "DESCRIPTIONS" + suffix, "Point descriptions",
                  Slice(descriptions, begin, end), kC3dLabelWidth);
  }

  const int analog = ps.AddGroup("ANALOG", "Analog data parameters");
  ps.AddInt16(analog, "USED", "Number of analog channels", {0}, true);
  // 0 Hz keeps ANALOG:RATE / POINT:RATE equal to the header's 0 analog samples per frame.
  ps.AddFloat(analog, "RATE", "Analog sample rate (Hz)", 0.0f);

  const int trial = ps.AddGroup("TRIAL", "Trial frame range (32-bit: low word, high word)");
  ps.AddInt16(trial, "ACTUAL_START_FIELD", "First frame", {1, 0}, false);
  ps.AddInt16(trial, "ACTUAL_END_FIELD", "Last frame", {frame_count & 0xFFFF, frame_count >> 16},
              false);

  const int manufacturer = ps.AddGroup("MANUFACTURER", "Software that wrote this file");
  ps.AddString(manufacturer, "COMPANY", "Company", "yubi");
  ps.AddString(manufacturer, "SOFTWARE", "Software", "yubi");
  ps.AddString(manufacturer, "VERSION_LABEL", "Software version",
               options.version_label.empty() ? std::string(YUBI_VERSION) : options.version_label);
  return ps;
}

std::vector<uint8_t> BuildHeader(size_t points, uint32_t frame_count, float scale,
                                 uint32_t data_start, float rate) {
  std::vector<uint8_t> h(kBlockBytes, 0);
  // Word 1 is two bytes: parameter start block and format key.
  h[0] = kParameterStartBlock;
  h[1] = kDataFormatKey;
  SetU16(h, 2, static_cast<uint16_t>(points));
  SetU16(h, 3, 0);  // analog measurements per frame
  // Words 4-5: first and last frame, 1-based; capped at 65535 (the count is in the parameters).
  SetU16(h, 4, 1);
  SetU16(h, 5, static_cast<uint16_t>(std::min(frame_count, kMaxShortFrames)));
  SetU16(h, 6, 0);  // maximum interpolation gap: yubi does not interpolate
  SetF32(h, 7, -scale);
  SetU16(h, 9, static_cast<uint16_t>(data_start));
  SetU16(h, 10, 0);  // analog samples per frame
  SetF32(h, 11, rate);
  // Word 148 (label and range section key) stays 0: there is no such section. Word 150 says
  // event labels have four characters; word 151: no events.
  SetU16(h, 150, kEventLabelKey);
  SetU16(h, 151, 0);
  return h;
}

}  // namespace

void WriteC3d(const std::string& path, const C3dWriteOptions& options,
              const std::vector<std::vector<C3dPoint>>& frames) {
  CheckInput(path, options, frames);
  const size_t points = options.labels.size();
  const uint32_t frame_count = static_cast<uint32_t>(frames.size());
  const float scale = ScaleMagnitude(frames);
  const float rate = static_cast<float>(options.frame_rate);

  // The section's size does not depend on DATA_START's value, so size it first.
  const int param_blocks = BuildParameters(options, frame_count, scale, 0).Blocks();
  if (param_blocks > kMaxParameterBlocks)
    throw InputError(path + ": too many points (" + std::to_string(points) +
                     ") for the C3D parameter section");
  const uint32_t data_start = kParameterStartBlock + param_blocks;
  const std::vector<uint8_t> parameters =
      BuildParameters(options, frame_count, scale, data_start).Serialize();
  const std::vector<uint8_t> header = BuildHeader(points, frame_count, scale, data_start, rate);

  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path + ": cannot be written: " + std::strerror(errno));
  auto put = [&out](const std::vector<uint8_t>& bytes) {
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  };
  put(header);
  put(parameters);
  // Frame by frame, so long recordings never need the whole data section in memory.
  std::vector<uint8_t> buffer;
  buffer.reserve(points * 16);
  for (const auto& frame : frames) {
    buffer.clear();
    for (const C3dPoint& pt : frame) {
      // The spec's invalid point has zero coordinates.
      const Eigen::Vector3f pos = pt.valid ? pt.pos : Eigen::Vector3f::Zero();
      PutF32(buffer, pos.x());
      PutF32(buffer, pos.y());
      PutF32(buffer, pos.z());
      PutF32(buffer, ResidualWord(pt, scale));
    }
    put(buffer);
  }
  // The file ends on a whole block, as C3D sections do.
  const size_t data_bytes = static_cast<size_t>(frame_count) * points * 16;
  const size_t tail = (kBlockBytes - data_bytes % kBlockBytes) % kBlockBytes;
  put(std::vector<uint8_t>(tail, 0));
  out.close();
  if (!out) {
    std::error_code ec;
    std::filesystem::remove(path, ec);
    throw InputError(path + ": write failed");
  }
}

std::vector<C3dPoint> MarkerPointsForC3d(const MarkerFrame& frame,
                                         const std::vector<std::string>& labels) {
  std::vector<C3dPoint> row(labels.size());
  std::vector<bool> measured(labels.size(), false);
  for (const MarkerPoint& p : frame.points) {
    const auto it = std::find(labels.begin(), labels.end(), p.label);
    if (it == labels.end()) continue;
    const size_t j = static_cast<size_t>(it - labels.begin());
    C3dPoint& c = row[j];
    const bool filled = p.filled || p.source != PointSource::kMeasured;
    // A measured point wins over a filled one of the same label.
    if (c.valid && (measured[j] || filled)) continue;
    c.pos = p.position.cast<float>();
    c.camera_mask = filled ? 0 : static_cast<uint8_t>(p.camera_mask & 0x7F);  // 7 camera bits
    if (filled) {
      c.residual_mm = 0.f;
    } else {
      // Any positive value is stored as at least one residual unit: "measured".
      c.residual_mm = std::isfinite(p.residual_mm) && p.residual_mm > 0
                          ? static_cast<float>(p.residual_mm)
                          : std::numeric_limits<float>::min();
    }
    c.valid = true;
    measured[j] = !filled;
  }
  return row;
}

}  // namespace yubi
