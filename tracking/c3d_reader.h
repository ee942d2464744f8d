#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace yubi {

// C3D reader (docs/formats.md), written from the C3D User Guide (c3d.org) on its own: it shares
// no code or constants with tracking/c3d_writer.*, so a misreading of the format in the writer is
// not mirrored here. It reads what Vicon, Qualisys, OptiTrack, NDI, BTS and Kistler write: the
// three processor types (Intel, DEC with VAX floats, SGI/MIPS big-endian), floating-point
// (negative POINT:SCALE) and 16-bit integer (positive) storage, LABELS2/LABELS3… beyond 255
// points, frame counts beyond 65535 (TRIAL:ACTUAL_*_FIELD or POINT:LONG_FRAMES), residuals and
// camera masks. Coordinates and residuals are converted from POINT:UNITS to millimetres. Analog
// samples are skipped (their channel count and rate are reported).

enum class C3dProcessor : uint8_t { kIntel = 84, kDec = 85, kSgi = 86 };
// "Intel" | "DEC" | "SGI/MIPS".
const char* C3dProcessorName(C3dProcessor p);

// One parameter record, its values decoded to host numbers.
struct C3dParameter {
  std::string group;  // upper case
  std::string name;   // upper case
  std::string description;
  bool locked = false;         // negative name length
  int type = 0;                // bytes per element: -1 character, 1 byte, 2 16-bit integer, 4 float
  std::vector<int> dims;       // FORTRAN order: dims[0] varies fastest
  std::vector<double> values;  // numbers (16-bit integers signed, bytes unsigned); empty for text
  std::string text;            // the raw characters of a character parameter

  // A character array as strings of dims[0] characters, trailing blanks and NULs removed.
  std::vector<std::string> Strings() const;
  // The first value: a number (a 16-bit integer read as unsigned when `unsigned16`, as counts
  // are), or the first string parsed as one. Throws InputError when there is none.
  double Number(bool unsigned16 = false) const;
};

struct C3dGroup {
  int id = 0;
  std::string name;  // upper case
  std::string description;
};

// The header record's words as stored (1-based word numbers of the guide in comments); the
// parameters, where present, are what the reader goes by.
struct C3dHeader {
  int parameter_block = 0;    // word 1, first byte
  int format_key = 0;         // word 1, second byte: 0x50
  int points = 0;             // word 2
  int analog_per_frame = 0;   // word 3: analog samples per 3-D frame, all channels
  int first_frame = 0;        // word 4 (unsigned)
  int last_frame = 0;         // word 5 (unsigned)
  int max_gap = 0;            // word 6
  float scale = 0;            // words 7-8
  int data_start = 0;         // word 9
  int analog_samples = 0;     // word 10: analog samples per 3-D frame and channel
  float frame_rate = 0;       // words 11-12
  int label_range_key = 0;    // word 148: 12345 when a label and range section exists
  int label_range_block = 0;  // word 149
  int event_label_key = 0;    // word 150: 12345 when event labels have 4 characters
  int events = 0;             // word 151
};

struct C3dSample {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // mm; zero when invalid
  // mm; 0: valid but not measured (interpolated or filled by the software that wrote it); -1 when
  // invalid.
  double residual = -1;
  uint8_t camera_mask = 0;  // bit i: camera i + 1 saw the point (7 bits)
  bool valid = false;       // false: a gap (negative residual word)
  // The residual word as a signed 16-bit integer (float files: the float, converted): cameras in
  // the high byte, the residual in units of |POINT:SCALE| in the low byte; negative for a gap.
  int residual_word = -1;
};

struct C3dFile {
  std::string path;
  size_t file_bytes = 0;
  C3dProcessor processor = C3dProcessor::kIntel;
  C3dHeader header;
  int parameter_blocks = 0;  // the parameter section's size in 512-byte blocks, as it says
  std::vector<C3dGroup> groups;
  std::vector<C3dParameter> parameters;  // file order

  int points = 0;    // POINT:USED
  double scale = 0;  // POINT:SCALE as stored: < 0 float data, > 0 16-bit integer data
  bool float_storage = true;
  double frame_rate = 0;    // POINT:RATE, Hz
  std::string units;        // POINT:UNITS as stored ("mm" when absent)
  double to_mm = 1;         // factor from the file's units to millimetres
  int64_t first_frame = 1;  // the file's number of its first frame (1-based in C3D)
  int64_t frame_count = 0;
  size_t data_offset = 0;           // byte offset of the first frame
  int analog_per_frame = 0;         // analog samples per 3-D frame, all channels (header word 3)
  int analog_channels = 0;          // ANALOG:USED
  double analog_rate = 0;           // ANALOG:RATE, Hz
  std::vector<std::string> labels;  // POINT:LABELS, LABELS2, …, one per point
  std::vector<std::string> descriptions;  // POINT:DESCRIPTIONS, …, one per point ("" if none)
  std::vector<std::vector<C3dSample>> frames;  // [frame][point]
  // The frame count the file declares when it was cut short and read with allow_truncated (its
  // whole frames only, frame_count of them); 0 otherwise.
  int64_t declared_frames = 0;

  const C3dParameter* Find(const std::string& group, const std::string& name) const;
};

struct C3dReadOptions {
  // A data section cut short (a copy or recording that stopped) reads its whole frames instead
  // of failing (one at least: cut before its first, it is still refused).
  bool allow_truncated = false;
};

// Reads a whole C3D file. Throws InputError naming the file and the place (a byte offset, or the
// parameter GROUP:NAME) when it is not C3D, is truncated, or its parameters contradict
// themselves; a file with no 3-D points reads (points == 0), as analog-only files are valid C3D.
C3dFile ReadC3d(const std::string& path, const C3dReadOptions& options = {});

}  // namespace yubi
