#include "tracking/c3d_reader.h"

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>

#include "util/error.h"

namespace yubi {
namespace {

constexpr size_t kBlock = 512;
constexpr int kFormatKey = 0x50;

std::string Upper(std::string s) {
  for (char& c : s)
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  return s;
}

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0' || s.back() == '\t')) s.pop_back();
  size_t b = 0;
  while (b < s.size() && (s[b] == ' ' || s[b] == '\t')) ++b;
  return s.substr(b);
}

// The file's bytes, read in its processor's order.
class Bytes {
 public:
  Bytes(const std::vector<uint8_t>& b, const std::string& path) : b_(b), path_(path) {}
  void SetProcessor(C3dProcessor p) { p_ = p; }

  [[noreturn]] void Fail(size_t at, const std::string& what) const {
    throw InputError(path_ + ": byte " + std::to_string(at) + ": " + what);
  }
  void Need(size_t at, size_t n, const char* what) const {
    if (at > b_.size() || n > b_.size() - at)
      Fail(at, std::string(what) + " runs past the end of the file (" + std::to_string(b_.size()) +
                   " bytes): truncated?");
  }
  uint8_t U8(size_t at) const {
    Need(at, 1, "a byte");
    return b_[at];
  }
  int8_t I8(size_t at) const { return static_cast<int8_t>(U8(at)); }
  uint16_t U16(size_t at) const {
    Need(at, 2, "a 16-bit word");
    if (p_ == C3dProcessor::kSgi) return static_cast<uint16_t>((b_[at] << 8) | b_[at + 1]);
    return static_cast<uint16_t>(b_[at] | (b_[at + 1] << 8));
  }
  int16_t I16(size_t at) const { return static_cast<int16_t>(U16(at)); }
  float F32(size_t at) const {
    Need(at, 4, "a float");
    const uint8_t* q = b_.data() + at;
    switch (p_) {
      case C3dProcessor::kIntel:
        return std::bit_cast<float>(
            static_cast<uint32_t>(q[0] | (q[1] << 8) | (q[2] << 16) | (uint32_t{q[3]} << 24)));
      case C3dProcessor::kSgi:
        return std::bit_cast<float>(
            static_cast<uint32_t>((uint32_t{q[0]} << 24) | (q[1] << 16) | (q[2] << 8) | q[3]));
      case C3dProcessor::kDec: {
        // VAX F_floating: two little-endian 16-bit words, the sign and exponent in the first.
        // With the words swapped the bits read as IEEE with an exponent bias of 128 (not 127) and
        // the hidden bit at 0.5 (not 1), so the IEEE reading is 4 times the value; exponent 0 is
        // zero (or reserved).
        const uint32_t bits =
            static_cast<uint32_t>(q[2] | (q[3] << 8) | (q[0] << 16)) | (uint32_t{q[1]} << 24);
        if (((bits >> 23) & 0xFF) == 0) return 0.0f;
        return std::ldexp(std::bit_cast<float>(bits), -2);
      }
    }
    return 0.0f;
  }
  std::string Str(size_t at, size_t n) const {
    Need(at, n, "a name or text");
    return std::string(b_.begin() + static_cast<std::ptrdiff_t>(at),
                       b_.begin() + static_cast<std::ptrdiff_t>(at + n));
  }
  size_t size() const { return b_.size(); }

 private:
  const std::vector<uint8_t>& b_;
  std::string path_;
  C3dProcessor p_ = C3dProcessor::kIntel;
};

// Header word w (1-based, as the guide numbers them) starts at this byte.
size_t Word(int w) { return 2 * static_cast<size_t>(w - 1); }

[[noreturn]] void FailParam(const std::string& path, const std::string& group,
                            const std::string& name, const std::string& what) {
  throw InputError(path + ": parameter " + group + ":" + name + ": " + what);
}

// A list split over NAME, NAME2, NAME3, … (each holds at most 255 entries).
std::vector<std::string> Concatenated(const C3dFile& f, const std::string& name) {
  std::vector<std::string> all;
  for (int part = 1;; ++part) {
    const C3dParameter* p = f.Find("POINT", part == 1 ? name : name + std::to_string(part));
    if (!p) break;
    if (p->type != -1) FailParam(f.path, "POINT", p->name, "is not text");
    for (std::string& s : p->Strings()) all.push_back(std::move(s));
  }
  return all;
}

// Millimetres per unit; 0 for a unit not known.
double MillimetresPer(const std::string& units) {
  std::string u;
  for (char c : units) u += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  if (u.empty() || u == "mm" || u == "millimeters" || u == "millimetres") return 1;
  if (u == "cm") return 10;
  if (u == "m" || u == "meters" || u == "metres") return 1000;
  if (u == "in" || u == "inch" || u == "inches") return 25.4;
  if (u == "ft") return 304.8;
  return 0;
}

}  // namespace

const char* C3dProcessorName(C3dProcessor p) {
  switch (p) {
    case C3dProcessor::kIntel:
      return "Intel";
    case C3dProcessor::kDec:
      return "DEC";
    case C3dProcessor::kSgi:
      return "SGI/MIPS";
  }
  return "?";
}

std::vector<std::string> C3dParameter::Strings() const {
  std::vector<std::string> v;
  if (type != -1) return v;
  const size_t width = dims.empty() ? text.size() : static_cast<size_t>(dims[0]);
  if (width == 0) return v;
  for (size_t i = 0; i + width <= text.size(); i += width) v.push_back(Trim(text.substr(i, width)));
  return v;
}

double C3dParameter::Number(bool unsigned16) const {
  if (type == -1) {
    const auto s = Strings();
    if (!s.empty()) {
      char* end = nullptr;
      const double v = std::strtod(s[0].c_str(), &end);
      if (end != s[0].c_str()) return v;
    }
  } else if (!values.empty()) {
    if (type == 2 && unsigned16 && values[0] < 0) return values[0] + 65536;
    return values[0];
  }
  throw InputError("parameter " + group + ":" + name + " holds no number");
}

const C3dParameter* C3dFile::Find(const std::string& group, const std::string& name) const {
  for (const C3dParameter& p : parameters)
    if (p.group == group && p.name == name) return &p;
  return nullptr;
}

C3dFile ReadC3d(const std::string& path, const C3dReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot be opened: " + std::strerror(errno));
  const std::vector<uint8_t> raw((std::istreambuf_iterator<char>(in)),
                                 std::istreambuf_iterator<char>());
  Bytes b(raw, path);
  C3dFile f;
  f.path = path;
  f.file_bytes = raw.size();
  if (raw.size() < kBlock)
    throw InputError(path + ": " + std::to_string(raw.size()) +
                     " bytes, shorter than a C3D header (512): not a C3D file, or truncated");

  // Word 1 is two single bytes, readable before the byte order is known.
  const int parameter_block = b.U8(0);
  if (b.U8(1) != kFormatKey)
    b.Fail(1, "the C3D key is " + std::to_string(b.U8(1)) + ", not 80 (0x50): not a C3D file");
  if (parameter_block < 2)
    b.Fail(0, "the parameter section cannot start at block " + std::to_string(parameter_block));
  const size_t ps = (static_cast<size_t>(parameter_block) - 1) * kBlock;
  b.Need(ps, 4, "the parameter section header");
  const int processor = b.U8(ps + 3);
  if (processor < 84 || processor > 86)
    b.Fail(ps + 3, "processor type " + std::to_string(processor) +
                       " is not 84 (Intel), 85 (DEC) or 86 (SGI/MIPS)");
  f.processor = static_cast<C3dProcessor>(processor);
  b.SetProcessor(f.processor);

  C3dHeader& h = f.header;
  h.parameter_block = parameter_block;
  h.format_key = b.U8(1);
  h.points = b.U16(Word(2));
  h.analog_per_frame = b.U16(Word(3));
  h.first_frame = b.U16(Word(4));
  h.last_frame = b.U16(Word(5));
  h.max_gap = b.U16(Word(6));
  h.scale = b.F32(Word(7));
  h.data_start = b.U16(Word(9));
  h.analog_samples = b.U16(Word(10));
  h.frame_rate = b.F32(Word(11));
  h.label_range_key = b.U16(Word(148));
  h.label_range_block = b.U16(Word(149));
  h.event_label_key = b.U16(Word(150));
  h.events = b.I16(Word(151));
  f.parameter_blocks = b.U8(ps + 2);
  const int header_points = h.points;
  const int header_analog = h.analog_per_frame;
  const int header_first = h.first_frame;
  const int header_last = h.last_frame;
  const float header_scale = h.scale;
  const int header_data_start = h.data_start;
  const float header_rate = h.frame_rate;

  // Parameter records from byte 5 of the section; each one's offset (counted from the offset's
  // own first byte) leads to the next, and an offset of 0 (or an empty name) ends the list.
  std::vector<std::pair<int, C3dParameter>> by_id;  // a group may come after its parameters
  size_t at = ps + 4;
  while (true) {
    const int8_t signed_len = b.I8(at);
    const int8_t id = b.I8(at + 1);
    const int name_len = std::abs(static_cast<int>(signed_len));
    if (name_len == 0 || id == 0) break;  // writers end the list with an empty record
    const std::string name = Upper(b.Str(at + 2, static_cast<size_t>(name_len)));
    const size_t offset_at = at + 2 + static_cast<size_t>(name_len);
    const int offset = b.I16(offset_at);
    size_t p = offset_at + 2;
    if (id < 0) {
      C3dGroup g;
      g.id = -id;
      g.name = name;
      const int dlen = b.U8(p);
      g.description = b.Str(p + 1, static_cast<size_t>(dlen));
      p += 1 + static_cast<size_t>(dlen);
      f.groups.push_back(g);
    } else {
      C3dParameter prm;
      prm.name = name;
      prm.locked = signed_len < 0;
      prm.type = b.I8(p);
      if (prm.type != -1 && prm.type != 1 && prm.type != 2 && prm.type != 4)
        b.Fail(p, "parameter " + name + " has type " + std::to_string(prm.type) +
                      " (not -1, 1, 2 or 4)");
      const int ndims = b.U8(p + 1);
      if (ndims > 7)
        b.Fail(p + 1,
               "parameter " + name + " has " + std::to_string(ndims) + " dimensions (7 at most)");
      p += 2;
      size_t count = 1;
      for (int d = 0; d < ndims; ++d) {
        prm.dims.push_back(b.U8(p + static_cast<size_t>(d)));
        count *= static_cast<size_t>(prm.dims.back());
      }
      p += static_cast<size_t>(ndims);
      const size_t elem = prm.type < 0 ? 1 : static_cast<size_t>(prm.type);
      b.Need(p, count * elem, ("the values of parameter " + name).c_str());
      if (prm.type == -1) {
        prm.text = b.Str(p, count);
      } else {
        prm.values.reserve(count);
        for (size_t i = 0; i < count; ++i) {
          const size_t q = p + i * elem;
          prm.values.push_back(prm.type == 1   ? static_cast<double>(b.U8(q))
                               : prm.type == 2 ? static_cast<double>(b.I16(q))
                                               : static_cast<double>(b.F32(q)));
        }
      }
      p += count * elem;
      const int dlen = b.U8(p);
      prm.description = b.Str(p + 1, static_cast<size_t>(dlen));
      p += 1 + static_cast<size_t>(dlen);
      by_id.emplace_back(id, std::move(prm));
    }
    if (offset == 0) break;
    const size_t next = offset_at + static_cast<size_t>(offset);
    if (offset < 0 || next < offset_at + 2)
      b.Fail(offset_at, "record " + name + ": offset " + std::to_string(offset) +
                            " does not lead forward to the next record");
    at = next;
  }
  for (auto& [id, prm] : by_id) {
    for (const C3dGroup& g : f.groups)
      if (g.id == id) prm.group = g.name;
    if (prm.group.empty())
      throw InputError(path + ": parameter " + prm.name + " belongs to no group (id " +
                       std::to_string(id) + ")");
    if (f.Find(prm.group, prm.name) == nullptr) f.parameters.push_back(std::move(prm));
  }

  // The parameters rule; the header words stand in where a writer left one out.
  auto number = [&f](const char* group, const char* name, double fallback, bool unsigned16) {
    const C3dParameter* p = f.Find(group, name);
    if (!p) return fallback;
    try {
      return p->Number(unsigned16);
    } catch (const InputError& e) {
      throw InputError(f.path + ": " + e.what());
    }
  };
  const double used = number("POINT", "USED", header_points, true);
  if (!(used >= 0 && used <= 65535)) FailParam(path, "POINT", "USED", "bad point count");
  f.points = static_cast<int>(used);
  f.scale = number("POINT", "SCALE", header_scale, false);
  if (!std::isfinite(f.scale) || f.scale == 0)
    FailParam(path, "POINT", "SCALE", "is " + std::to_string(f.scale) + " (must be non-zero)");
  f.float_storage = f.scale < 0;
  f.frame_rate = number("POINT", "RATE", header_rate, false);
  if (!std::isfinite(f.frame_rate) || f.frame_rate <= 0) f.frame_rate = header_rate;
  if (!std::isfinite(f.frame_rate) || f.frame_rate <= 0)
    FailParam(path, "POINT", "RATE", "the frame rate is not positive");
  const double data_start = number("POINT", "DATA_START", header_data_start, true);
  if (!(data_start >= 2 && data_start <= 65535))
    FailParam(path, "POINT", "DATA_START",
              "block " + std::to_string(data_start) + " cannot hold the data");
  f.data_offset = (static_cast<size_t>(data_start) - 1) * kBlock;
  if (const C3dParameter* u = f.Find("POINT", "UNITS")) {
    const auto s = u->Strings();
    f.units = s.empty() ? std::string() : s[0];
  }
  f.to_mm = MillimetresPer(f.units);
  if (f.to_mm == 0) FailParam(path, "POINT", "UNITS", "unit '" + f.units + "' is not known");
  if (f.units.empty()) f.units = "mm";
  f.analog_per_frame = header_analog;
  // Counts are whole numbers a file can hold (a float or text parameter may say anything).
  auto count_of = [&](const char* group, const char* name, double max) {
    const double v = number(group, name, 0, true);
    if (!(v >= 0 && v <= max))
      FailParam(path, group, name, "count " + std::to_string(v) + " is not one a file can hold");
    return static_cast<int64_t>(v);
  };
  f.analog_channels = static_cast<int>(count_of("ANALOG", "USED", 65535));
  f.analog_rate = number("ANALOG", "RATE", 0, false);

  f.labels = Concatenated(f, "LABELS");
  f.descriptions = Concatenated(f, "DESCRIPTIONS");
  f.labels.resize(static_cast<size_t>(f.points));  // writers may reserve more entries than used
  f.descriptions.resize(static_cast<size_t>(f.points));

  // Frame count: POINT:FRAMES (unsigned 16 bits) or the header's range; when either is full
  // (65535), the 32-bit TRIAL range (low word, high word) or POINT:LONG_FRAMES holds it.
  f.first_frame = header_first;
  int64_t count = header_last >= header_first ? header_last - header_first + 1 : 0;
  if (f.Find("POINT", "FRAMES")) count = count_of("POINT", "FRAMES", 4294967295.0);
  const C3dParameter* trial_start = f.Find("TRIAL", "ACTUAL_START_FIELD");
  const C3dParameter* trial_end = f.Find("TRIAL", "ACTUAL_END_FIELD");
  auto long_value = [](const C3dParameter* p) {
    auto w = [p](size_t i) {
      const double v = p->values.at(i);
      return static_cast<int64_t>(v < 0 ? v + 65536 : v);
    };
    return w(0) + (w(1) << 16);
  };
  const bool trial = trial_start && trial_end && trial_start->type == 2 && trial_end->type == 2 &&
                     trial_start->values.size() >= 2 && trial_end->values.size() >= 2;
  if (count == 65535 || header_last == 65535) {
    if (trial && long_value(trial_end) >= long_value(trial_start)) {
      f.first_frame = long_value(trial_start);
      count = long_value(trial_end) - long_value(trial_start) + 1;
    } else if (f.Find("POINT", "LONG_FRAMES")) {
      count = count_of("POINT", "LONG_FRAMES", 4294967295.0);
    }
  }
  if (count < 0) FailParam(path, "POINT", "FRAMES", "the frame count is negative");
  f.frame_count = count;

  // Each frame: per point X, Y, Z and the residual word, then the frame's analog samples; 4-byte
  // floats or 16-bit integers (scaled by POINT:SCALE) after the storage.
  const size_t word = f.float_storage ? 4 : 2;
  const size_t frame_bytes =
      (static_cast<size_t>(f.points) * 4 + static_cast<size_t>(f.analog_per_frame)) * word;
  if (f.frame_count > 0 && frame_bytes > 0) {
    const size_t need = frame_bytes * static_cast<size_t>(f.frame_count);
    if (f.data_offset > raw.size() || need > raw.size() - f.data_offset) {
      const size_t whole =
          f.data_offset > raw.size() ? 0 : (raw.size() - f.data_offset) / frame_bytes;
      // Cut short before its first whole frame, it holds nothing to read.
      if (options.allow_truncated && whole > 0) {
        f.declared_frames = f.frame_count;
        f.frame_count = static_cast<int64_t>(whole);
      } else {
        b.Fail(f.data_offset + whole * frame_bytes,
               "frame " + std::to_string(whole + 1) + " of " + std::to_string(f.frame_count) +
                   " runs past the end of the file (" + std::to_string(raw.size()) +
                   " bytes): truncated");
      }
    }
  }
  const double unit = std::fabs(f.scale);
  const double coord_scale = f.float_storage ? f.to_mm : f.scale * f.to_mm;
  // Analog-only files keep no empty frames (their count alone can be large).
  if (f.points > 0) f.frames.assign(static_cast<size_t>(f.frame_count), {});
  size_t d = f.data_offset;
  for (auto& frame : f.frames) {
    frame.resize(static_cast<size_t>(f.points));
    for (int i = 0; i < f.points; ++i) {
      C3dSample& s = frame[static_cast<size_t>(i)];
      const size_t q = d + static_cast<size_t>(i) * 4 * word;
      double xyz[3];
      double w4;
      if (f.float_storage) {
        for (int k = 0; k < 3; ++k) xyz[k] = b.F32(q + 4 * static_cast<size_t>(k));
        w4 = b.F32(q + 12);
      } else {
        for (int k = 0; k < 3; ++k) xyz[k] = b.I16(q + 2 * static_cast<size_t>(k));
        w4 = b.I16(q + 6);
      }
      // The residual word is a signed 16-bit integer (a float holding one, in float files):
      // negative marks a gap; else the high byte holds the cameras, the low byte the residual in
      // units of |POINT:SCALE|.
      if (w4 < 0) s.residual_word = static_cast<int>(std::max(w4, -32768.0));
      if (!(w4 >= 0) || !std::isfinite(xyz[0]) || !std::isfinite(xyz[1]) || !std::isfinite(xyz[2]))
        continue;
      const int w = static_cast<int>(std::min(w4, 32767.0));
      s.valid = true;
      s.residual_word = w;
      s.position = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]) * coord_scale;
      s.camera_mask = static_cast<uint8_t>((w >> 8) & 0x7F);
      s.residual = static_cast<double>(w & 0xFF) * unit * f.to_mm;
    }
    d += frame_bytes;
  }
  return f;
}

}  // namespace yubi
