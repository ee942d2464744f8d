#pragma once

// A small C3D reader for tests, written from the C3D User Guide (c3d.org) on its own: it shares
// no code or constants with tracking/c3d_writer.*, so a misreading of the format in the writer is
// not mirrored here and goes unnoticed. It reads Intel-order, floating-point 3-D files (what
// yubi writes); other processor types and integer data are refused rather than guessed at.

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

namespace yubi::test_c3d {

// One parameter record. Arrays keep the file's FORTRAN order: dims[0] varies fastest.
struct Parameter {
  std::string group;  // upper case
  std::string name;   // upper case
  std::string description;
  bool locked = false;  // negative name length
  int type = 0;         // bytes per element: -1 character, 1 byte, 2 16-bit integer, 4 float
  std::vector<int> dims;
  std::vector<uint8_t> data;

  size_t ElementBytes() const { return type < 0 ? 1 : static_cast<size_t>(type); }
  size_t Count() const { return data.size() / ElementBytes(); }

  std::vector<int> Ints() const {  // 16-bit integers, signed
    Expect(2);
    std::vector<int> v;
    for (size_t i = 0; i + 1 < data.size(); i += 2)
      v.push_back(static_cast<int16_t>(data[i] | (data[i + 1] << 8)));
    return v;
  }
  std::vector<unsigned> UInts() const {  // 16-bit integers read as unsigned (frame counts)
    Expect(2);
    std::vector<unsigned> v;
    for (size_t i = 0; i + 1 < data.size(); i += 2) v.push_back(data[i] | (data[i + 1] << 8));
    return v;
  }
  std::vector<float> Floats() const {
    Expect(4);
    std::vector<float> v;
    for (size_t i = 0; i + 3 < data.size(); i += 4) {
      uint32_t bits = 0;
      for (int k = 3; k >= 0; --k) bits = (bits << 8) | data[i + k];  // Intel: low byte first
      v.push_back(std::bit_cast<float>(bits));
    }
    return v;
  }
  // A character array as strings of dims[0] characters, trailing spaces removed (the padding).
  std::vector<std::string> Strings() const {
    Expect(-1);
    std::vector<std::string> v;
    const size_t width = dims.empty() ? data.size() : static_cast<size_t>(dims[0]);
    if (width == 0) return v;
    for (size_t i = 0; i + width <= data.size(); i += width) {
      std::string s(data.begin() + i, data.begin() + i + width);
      while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
      v.push_back(s);
    }
    return v;
  }
  std::string String() const {
    const auto v = Strings();
    return v.empty() ? std::string() : v[0];
  }
  // The first value as a number, whatever its type; 16-bit integers as unsigned, as counts are.
  double Number() const {
    if (type == 2) return UInts().at(0);
    if (type == 4) return Floats().at(0);
    if (type == 1) return data.at(0);
    throw std::runtime_error(group + ":" + name + " is not a number");
  }

 private:
  void Expect(int t) const {
    if (type != t)
      throw std::runtime_error(group + ":" + name + " has type " + std::to_string(type) +
                               ", not " + std::to_string(t));
  }
};

struct Group {
  int id = 0;  // positive: parameters with this id belong to it
  std::string name;
  std::string description;
  bool locked = false;
};

// The header record and the header words the tests look at (1-based word numbers in comments).
struct Header {
  int parameter_block = 0;  // byte 1
  int format_key = 0;       // byte 2, 0x50
  int points = 0;           // word 2
  int analog_per_frame = 0;  // word 3: analog measurements per 3-D frame
  int first_frame = 0;      // word 4 (unsigned)
  int last_frame = 0;       // word 5 (unsigned)
  int max_gap = 0;          // word 6
  float scale = 0;          // words 7-8
  int data_start = 0;       // word 9
  int analog_samples = 0;   // word 10: analog samples per 3-D frame
  float frame_rate = 0;     // words 11-12
  int label_range_key = 0;  // word 148: 12345 when a label and range section exists
  int label_range_block = 0;  // word 149
  int event_label_key = 0;  // word 150: 12345 when event labels have 4 characters
  int events = 0;           // word 151
};

struct Sample {
  std::array<float, 3> xyz{};
  float word4 = 0;       // the raw 4th word
  bool valid = false;    // the 4th word, as a signed integer, is not negative
  int camera_mask = 0;   // high byte: bit i = camera i + 1
  int residual_byte = 0; // low byte
  float residual = -1;   // residual_byte × |POINT:SCALE|; -1 when invalid
};

struct File {
  size_t file_bytes = 0;
  Header header;
  int parameter_blocks = 0;  // parameter section header byte 3
  int processor_type = 0;    // byte 4: 84 Intel, 85 DEC, 86 MIPS
  std::vector<Group> groups;
  std::vector<Parameter> parameters;  // file order

  // Interpreted from the parameters, as the guide tells readers to.
  int points = 0;            // POINT:USED
  int data_start = 0;        // POINT:DATA_START
  float scale = 0;           // POINT:SCALE
  float rate = 0;            // POINT:RATE
  std::string units;         // POINT:UNITS
  std::vector<std::string> labels;        // LABELS, LABELS2, …
  std::vector<std::string> descriptions;  // DESCRIPTIONS, DESCRIPTIONS2, …
  int64_t first_frame = 0;   // TRIAL:ACTUAL_START_FIELD, else header word 4
  int64_t frame_count = 0;
  std::vector<std::vector<Sample>> frames;  // [frame][point]

  const Parameter* Find(const std::string& group, const std::string& name) const {
    for (const Parameter& p : parameters)
      if (p.group == group && p.name == name) return &p;
    return nullptr;
  }
  const Parameter& Get(const std::string& group, const std::string& name) const {
    const Parameter* p = Find(group, name);
    if (!p) throw std::runtime_error("no parameter " + group + ":" + name);
    return *p;
  }
  const Group* FindGroup(const std::string& name) const {
    for (const Group& g : groups)
      if (g.name == name) return &g;
    return nullptr;
  }
};

namespace internal {

class Bytes {
 public:
  Bytes(const std::vector<uint8_t>& b, const std::string& path) : b_(b), path_(path) {}
  [[noreturn]] void Fail(const std::string& what) const {
    throw std::runtime_error(path_ + ": " + what);
  }
  void Need(size_t at, size_t n) const {
    if (at + n > b_.size() || at + n < at) Fail("truncated at byte " + std::to_string(at));
  }
  uint8_t U8(size_t at) const { Need(at, 1); return b_[at]; }
  int8_t I8(size_t at) const { return static_cast<int8_t>(U8(at)); }
  uint16_t U16(size_t at) const {  // Intel: low byte first
    Need(at, 2);
    return static_cast<uint16_t>(b_[at] | (b_[at + 1] << 8));
  }
  int16_t I16(size_t at) const { return static_cast<int16_t>(U16(at)); }
  float F32(size_t at) const {
    Need(at, 4);
    uint32_t bits = 0;
    for (int i = 3; i >= 0; --i) bits = (bits << 8) | b_[at + i];
    return std::bit_cast<float>(bits);
  }
  std::string Str(size_t at, size_t n) const {
    Need(at, n);
    return std::string(b_.begin() + at, b_.begin() + at + n);
  }
  // Header word `w` (1-based), as the guide numbers them.
  size_t Word(int w) const { return 2 * static_cast<size_t>(w - 1); }

 private:
  const std::vector<uint8_t>& b_;
  std::string path_;
};

inline std::string Upper(std::string s) {
  for (char& c : s)
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  return s;
}

// A list parameter split over NAME, NAME2, NAME3, … (more than 255 entries).
inline std::vector<std::string> Concatenated(const File& f, const std::string& name) {
  std::vector<std::string> all;
  for (int part = 1;; ++part) {
    const Parameter* p = f.Find("POINT", part == 1 ? name : name + std::to_string(part));
    if (!p) break;
    for (std::string& s : p->Strings()) all.push_back(std::move(s));
  }
  return all;
}

}  // namespace internal

inline File Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot be opened");
  const std::vector<uint8_t> raw((std::istreambuf_iterator<char>(in)),
                                 std::istreambuf_iterator<char>());
  const internal::Bytes b(raw, path);
  File f;
  f.file_bytes = raw.size();
  constexpr size_t kBlock = 512;
  if (raw.size() < kBlock) b.Fail("shorter than the 512-byte header");

  // The first word is two single bytes, readable before the byte order is known.
  Header& h = f.header;
  h.parameter_block = b.U8(0);
  h.format_key = b.U8(1);
  if (h.parameter_block < 2) b.Fail("bad parameter block pointer");
  const size_t ps = (static_cast<size_t>(h.parameter_block) - 1) * kBlock;
  f.parameter_blocks = b.U8(ps + 2);
  f.processor_type = b.U8(ps + 3);
  if (f.processor_type != 84) b.Fail("processor type " + std::to_string(f.processor_type) +
                                     " (only Intel, 84, is read here)");
  h.points = b.U16(b.Word(2));
  h.analog_per_frame = b.U16(b.Word(3));
  h.first_frame = b.U16(b.Word(4));
  h.last_frame = b.U16(b.Word(5));
  h.max_gap = b.U16(b.Word(6));
  h.scale = b.F32(b.Word(7));
  h.data_start = b.U16(b.Word(9));
  h.analog_samples = b.U16(b.Word(10));
  h.frame_rate = b.F32(b.Word(11));
  h.label_range_key = b.U16(b.Word(148));
  h.label_range_block = b.U16(b.Word(149));
  h.event_label_key = b.U16(b.Word(150));
  h.events = b.I16(b.Word(151));

  // Parameter records start at byte 5 of the section; each one's offset (counted from the
  // offset's own first byte) leads to the next, and an offset of 0 ends the list.
  const size_t section_end = ps + static_cast<size_t>(f.parameter_blocks) * kBlock;
  if (section_end > raw.size()) b.Fail("parameter section runs past the end of the file");
  std::vector<std::pair<int, Parameter>> by_id;  // groups may come after their parameters
  size_t at = ps + 4;
  while (true) {
    if (at + 2 > section_end) b.Fail("parameter list runs past its section");
    const int8_t signed_len = b.I8(at);
    const int8_t id = b.I8(at + 1);
    const int name_len = std::abs(static_cast<int>(signed_len));
    if (name_len == 0) break;  // an empty record also ends the list in some writers' files
    const std::string name = internal::Upper(b.Str(at + 2, name_len));
    const size_t offset_at = at + 2 + name_len;
    const int16_t offset = b.I16(offset_at);
    size_t p = offset_at + 2;
    if (id < 0) {
      Group g;
      g.id = -id;
      g.name = name;
      g.locked = signed_len < 0;
      const int dlen = b.U8(p);
      g.description = b.Str(p + 1, dlen);
      p += 1 + dlen;
      f.groups.push_back(g);
    } else if (id > 0) {
      Parameter prm;
      prm.name = name;
      prm.locked = signed_len < 0;
      prm.type = b.I8(p);
      if (prm.type != -1 && prm.type != 1 && prm.type != 2 && prm.type != 4)
        b.Fail("parameter " + name + " has bad type " + std::to_string(prm.type));
      const int ndims = b.U8(p + 1);
      if (ndims > 7) b.Fail("parameter " + name + " has " + std::to_string(ndims) + " dimensions");
      p += 2;
      size_t count = 1;
      for (int d = 0; d < ndims; ++d) {
        prm.dims.push_back(b.U8(p + d));
        count *= prm.dims.back();
      }
      p += ndims;
      const size_t bytes = count * prm.ElementBytes();
      b.Need(p, bytes);
      prm.data.assign(raw.begin() + p, raw.begin() + p + bytes);
      p += bytes;
      const int dlen = b.U8(p);
      prm.description = b.Str(p + 1, dlen);
      p += 1 + dlen;
      by_id.emplace_back(id, std::move(prm));
    } else {
      b.Fail("record " + name + " has group id 0");
    }
    if (offset == 0) break;
    const size_t next = offset_at + static_cast<size_t>(static_cast<int>(offset));
    if (offset < 0 || next < p || next > section_end)
      b.Fail("record " + name + ": offset does not lead past its contents within the section");
    at = next;
  }
  for (auto& [id, prm] : by_id) {
    for (const Group& g : f.groups)
      if (g.id == id) prm.group = g.name;
    if (prm.group.empty()) b.Fail("parameter " + prm.name + " belongs to no group");
    f.parameters.push_back(std::move(prm));
  }

  f.points = static_cast<int>(f.Get("POINT", "USED").Number());
  f.data_start = static_cast<int>(f.Get("POINT", "DATA_START").Number());
  f.scale = static_cast<float>(f.Get("POINT", "SCALE").Floats().at(0));
  f.rate = static_cast<float>(f.Get("POINT", "RATE").Number());
  if (const Parameter* u = f.Find("POINT", "UNITS")) f.units = u->String();
  f.labels = internal::Concatenated(f, "LABELS");
  f.descriptions = internal::Concatenated(f, "DESCRIPTIONS");

  // Frame count, by the guide's rules: POINT:FRAMES unless it is 65535, in which case the TRIAL
  // 32-bit frame range (low word + high word × 65536) or POINT:LONG_FRAMES holds it.
  f.first_frame = h.first_frame;
  const Parameter* start = f.Find("TRIAL", "ACTUAL_START_FIELD");
  const Parameter* end = f.Find("TRIAL", "ACTUAL_END_FIELD");
  auto long_value = [](const Parameter* p) {
    const auto w = p->UInts();
    return static_cast<int64_t>(w.at(0)) + (static_cast<int64_t>(w.at(1)) << 16);
  };
  if (start) f.first_frame = long_value(start);
  f.frame_count = static_cast<int64_t>(f.Get("POINT", "FRAMES").Number());
  if (f.frame_count == 65535) {
    if (start && end) {
      f.frame_count = long_value(end) - long_value(start) + 1;
    } else if (const Parameter* lf = f.Find("POINT", "LONG_FRAMES")) {
      f.frame_count = static_cast<int64_t>(lf->Number());
    }
  }

  if (f.scale >= 0) b.Fail("integer (positive POINT:SCALE) data is not read here");
  const float residual_unit = std::fabs(f.scale);
  // Each frame: per point X, Y, Z, 4th word, then the frame's analog samples, all 4-byte floats.
  const size_t frame_bytes = (static_cast<size_t>(f.points) * 4 + h.analog_per_frame) * 4;
  if (f.data_start < 2) b.Fail("bad POINT:DATA_START");
  size_t d = (static_cast<size_t>(f.data_start) - 1) * kBlock;
  b.Need(d, frame_bytes * static_cast<size_t>(f.frame_count));
  f.frames.resize(static_cast<size_t>(f.frame_count));
  for (auto& frame : f.frames) {
    frame.resize(f.points);
    for (int i = 0; i < f.points; ++i) {
      Sample& s = frame[i];
      const size_t q = d + static_cast<size_t>(i) * 16;
      s.xyz = {b.F32(q), b.F32(q + 4), b.F32(q + 8)};
      s.word4 = b.F32(q + 12);
      // The guide: the float 4th word is converted to a signed integer, then read as bytes.
      const int w = static_cast<int>(s.word4);
      s.valid = w >= 0;
      if (s.valid) {
        s.camera_mask = (w >> 8) & 0xFF;
        s.residual_byte = w & 0xFF;
        s.residual = static_cast<float>(s.residual_byte) * residual_unit;
      }
    }
    d += frame_bytes;
  }
  return f;
}

}  // namespace yubi::test_c3d
