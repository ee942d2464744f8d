#include "tracking/c3d_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "tracking/c3d_writer.h"
#include "tracking/marker_files.h"
#include "util/error.h"
#include "util/testing/real_data.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

std::string TempPath(const std::string& name) {
  const fs::path p = fs::temp_directory_path() /
                     ("yubi_c3d_reader_" + name + "_" + std::to_string(getpid()) + ".c3d");
  fs::remove(p);
  return p.string();
}

void WriteBytes(const std::string& path, const std::vector<uint8_t>& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// Expects ReadC3d (or, with markers, ReadMarkerRecording) to throw InputError naming the file
// and every fragment.
void ExpectError(const std::string& path, const std::vector<std::string>& fragments,
                 bool markers = false) {
  try {
    if (markers) {
      ReadMarkerRecording(path);
    } else {
      ReadC3d(path);
    }
    ADD_FAILURE() << "no error for " << path;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    for (const std::string& f : fragments) EXPECT_NE(what.find(f), std::string::npos) << what;
  }
}

// ---------------------------------------------------------------------------------------------
// A C3D file built byte by byte from the C3D User Guide, for what no real file here has: DEC and
// SGI processors, integer storage, other units, more than 255 points. Its encoders are plain
// transcriptions of the guide's layouts (VAX F_floating for DEC), independent of the reader.

struct Spec {
  C3dProcessor processor = C3dProcessor::kIntel;
  float scale = -0.1f;  // < 0: float storage
  float rate = 120;
  std::string units = "mm";
  std::vector<std::string> labels;
  int first_frame = 1;
  int analog_per_frame = 0;  // analog samples written (zeros) after the points of every frame
  // [frame][point]: x, y, z in stored units (float files) or integers (integer files), and the
  // residual word.
  std::vector<std::vector<std::array<float, 4>>> frames;
};

class Encoder {
 public:
  explicit Encoder(C3dProcessor p) : p_(p) {}
  void U8(std::vector<uint8_t>* b, int v) const { b->push_back(static_cast<uint8_t>(v)); }
  void I16(std::vector<uint8_t>* b, int v) const {
    const uint16_t u = static_cast<uint16_t>(v);
    if (p_ == C3dProcessor::kSgi) {
      b->push_back(static_cast<uint8_t>(u >> 8));
      b->push_back(static_cast<uint8_t>(u));
    } else {
      b->push_back(static_cast<uint8_t>(u));
      b->push_back(static_cast<uint8_t>(u >> 8));
    }
  }
  void F32(std::vector<uint8_t>* b, float v) const {
    if (p_ == C3dProcessor::kDec) {
      // VAX F: sign, 8-bit exponent biased by 128, 23 fraction bits with a hidden 0.1 (binary).
      // value = 0.1f × 2^(e - 128) = 1.f × 2^(e - 129): IEEE's fields with the exponent 2 higher.
      // Stored as two little-endian 16-bit words, the sign/exponent word first.
      uint32_t bits = 0;
      if (v != 0) {
        const uint32_t ieee = std::bit_cast<uint32_t>(v);
        const uint32_t e = ((ieee >> 23) & 0xFF) + 2;
        bits = (ieee & 0x807FFFFFu) | (e << 23);
      }
      const uint16_t hi = static_cast<uint16_t>(bits >> 16), lo = static_cast<uint16_t>(bits);
      for (uint16_t w : {hi, lo}) {
        b->push_back(static_cast<uint8_t>(w));
        b->push_back(static_cast<uint8_t>(w >> 8));
      }
      return;
    }
    const uint32_t u = std::bit_cast<uint32_t>(v);
    for (int i = 0; i < 4; ++i) {
      const int shift = p_ == C3dProcessor::kSgi ? 24 - 8 * i : 8 * i;
      b->push_back(static_cast<uint8_t>(u >> shift));
    }
  }

 private:
  C3dProcessor p_;
};

std::vector<uint8_t> Build(const Spec& s) {
  const Encoder e(s.processor);
  const bool fl = s.scale < 0;
  const int points = static_cast<int>(s.labels.size());
  const int frames = static_cast<int>(s.frames.size());

  // Parameter records: groups POINT (1) and ANALOG (2).
  std::vector<std::vector<uint8_t>> records;
  auto group = [&](int id, const std::string& name) {
    std::vector<uint8_t> r;
    e.U8(&r, static_cast<int>(name.size()));
    e.U8(&r, -id);
    r.insert(r.end(), name.begin(), name.end());
    records.push_back(r);  // the offset and description are added when serialised
  };
  auto param = [&](int id, const std::string& name, int type, std::vector<int> dims,
                   const std::vector<uint8_t>& data) {
    std::vector<uint8_t> r;
    e.U8(&r, static_cast<int>(name.size()));
    e.U8(&r, id);
    r.insert(r.end(), name.begin(), name.end());
    std::vector<uint8_t> body;
    e.U8(&body, type);
    e.U8(&body, static_cast<int>(dims.size()));
    for (int d : dims) e.U8(&body, d);
    body.insert(body.end(), data.begin(), data.end());
    r.insert(r.end(), body.begin(), body.end());
    records.push_back(r);
  };
  auto i16 = [&](int v) {
    std::vector<uint8_t> d;
    e.I16(&d, v);
    return d;
  };
  auto f32 = [&](float v) {
    std::vector<uint8_t> d;
    e.F32(&d, v);
    return d;
  };
  auto text = [](const std::string& t) { return std::vector<uint8_t>(t.begin(), t.end()); };
  group(1, "POINT");
  group(2, "ANALOG");
  param(1, "USED", 2, {}, i16(points));
  param(1, "FRAMES", 2, {}, i16(frames));
  param(1, "SCALE", 4, {}, f32(s.scale));
  param(1, "RATE", 4, {}, f32(s.rate));
  param(1, "UNITS", -1, {static_cast<int>(s.units.size())}, text(s.units));
  for (int begin = 0, part = 1; begin < points; begin += 255, ++part) {
    const int n = std::min(255, points - begin);
    std::string all;
    for (int i = begin; i < begin + n; ++i) {
      std::string l = s.labels[static_cast<size_t>(i)];
      l.resize(8, ' ');
      all += l;
    }
    param(1, part == 1 ? "LABELS" : "LABELS" + std::to_string(part), -1, {8, n}, text(all));
  }
  param(2, "USED", 2, {}, i16(0));
  param(1, "DATA_START", 2, {}, i16(0));  // patched below
  // Serialise: name, then offset to the next record, then the rest, then an empty description.
  std::vector<uint8_t> section = {1, 0x50, 0, static_cast<uint8_t>(s.processor)};
  size_t data_start_at = 0;
  for (size_t k = 0; k < records.size(); ++k) {
    const std::vector<uint8_t>& r = records[k];
    const size_t name_len = r[0];
    std::vector<uint8_t> head(r.begin(), r.begin() + 2 + static_cast<std::ptrdiff_t>(name_len));
    std::vector<uint8_t> rest(r.begin() + 2 + static_cast<std::ptrdiff_t>(name_len), r.end());
    rest.push_back(0);  // description length
    const bool last = k + 1 == records.size();
    std::vector<uint8_t> off;
    e.I16(&off, last ? 0 : static_cast<int>(2 + rest.size()));
    section.insert(section.end(), head.begin(), head.end());
    section.insert(section.end(), off.begin(), off.end());
    if (last) data_start_at = section.size() + 3;  // type, ndims=0, then the value
    section.insert(section.end(), rest.begin(), rest.end());
  }
  const int param_blocks = static_cast<int>((section.size() + 511) / 512);
  section.resize(static_cast<size_t>(param_blocks) * 512, 0);
  section[2] = static_cast<uint8_t>(param_blocks);
  const int data_start = 2 + param_blocks;
  {
    std::vector<uint8_t> d;
    e.I16(&d, data_start);
    section[data_start_at - 1] = d[0];  // ndims is 0: the value follows the type and ndims bytes
    section[data_start_at] = d[1];
  }

  std::vector<uint8_t> header;
  e.U8(&header, 2);
  e.U8(&header, 0x50);
  e.I16(&header, points);
  e.I16(&header, s.analog_per_frame);
  e.I16(&header, s.first_frame);
  e.I16(&header, s.first_frame + frames - 1);
  e.I16(&header, 0);
  e.F32(&header, s.scale);
  e.I16(&header, data_start);
  e.I16(&header, 0);
  e.F32(&header, s.rate);
  header.resize(512, 0);

  std::vector<uint8_t> file = header;
  file.insert(file.end(), section.begin(), section.end());
  for (const auto& frame : s.frames) {
    for (const auto& p : frame)
      for (float v : p) {
        if (fl) {
          e.F32(&file, v);
        } else {
          e.I16(&file, static_cast<int>(v));
        }
      }
    for (int a = 0; a < s.analog_per_frame; ++a) {
      if (fl) {
        e.F32(&file, 0);
      } else {
        e.I16(&file, 0);
      }
    }
  }
  file.resize((file.size() + 511) / 512 * 512, 0);
  return file;
}

// Residual word: cameras in the high byte, residual units in the low one.
float Word(int cameras, int residual) { return static_cast<float>((cameras << 8) | residual); }

Spec ThreePoints(C3dProcessor p, float scale) {
  Spec s;
  s.processor = p;
  s.scale = scale;
  s.labels = {"RFIN", "LFIN", "WRIST"};
  s.frames = {
      {{{100, -200, 300, Word(0x05, 3)}}, {{0, 0, 0, -1}}, {{-7, 8, 1234, Word(0x7F, 255)}}},
      {{{101, -201, 301, Word(0x01, 0)}}, {{5, 6, 7, Word(0x02, 1)}}, {{0, 0, 0, -1}}},
  };
  return s;
}

void ExpectThreePoints(const C3dFile& f, double unit_to_mm, double scale) {
  const double k = f.float_storage ? unit_to_mm : scale * unit_to_mm;
  const double res = std::fabs(scale) * unit_to_mm;
  EXPECT_EQ(f.points, 3);
  EXPECT_EQ(f.frame_count, 2);
  EXPECT_EQ(f.frame_rate, 120.0);
  EXPECT_EQ(f.labels, (std::vector<std::string>{"RFIN", "LFIN", "WRIST"}));
  ASSERT_EQ(f.frames.size(), 2u);
  const C3dSample& a = f.frames[0][0];
  EXPECT_TRUE(a.valid);
  EXPECT_EQ(a.position, Eigen::Vector3d(100 * k, -200 * k, 300 * k));
  EXPECT_EQ(a.camera_mask, 0x05);
  EXPECT_NEAR(a.residual, 3 * res, 1e-9);
  EXPECT_FALSE(f.frames[0][1].valid);  // a gap
  EXPECT_EQ(f.frames[0][1].residual, -1);
  EXPECT_EQ(f.frames[0][2].position, Eigen::Vector3d(-7 * k, 8 * k, 1234 * k));
  EXPECT_EQ(f.frames[0][2].camera_mask, 0x7F);
  EXPECT_NEAR(f.frames[0][2].residual, 255 * res, 1e-9);
  EXPECT_TRUE(f.frames[1][0].valid);  // residual 0: valid, not measured
  EXPECT_EQ(f.frames[1][0].residual, 0);
  EXPECT_NEAR(f.frames[1][1].residual, res, 1e-9);
  EXPECT_FALSE(f.frames[1][2].valid);
}

TEST(C3dReader, EveryProcessorAndStorage) {
  for (C3dProcessor p : {C3dProcessor::kIntel, C3dProcessor::kDec, C3dProcessor::kSgi}) {
    for (float scale : {-0.25f, 0.5f}) {
      SCOPED_TRACE(std::string(C3dProcessorName(p)) + (scale < 0 ? " float" : " integer"));
      const std::string path = TempPath("proc");
      WriteBytes(path, Build(ThreePoints(p, scale)));
      const C3dFile f = ReadC3d(path);
      EXPECT_EQ(f.processor, p);
      EXPECT_EQ(f.float_storage, scale < 0);
      EXPECT_EQ(f.scale, scale);
      ExpectThreePoints(f, 1, scale);
      fs::remove(path);
    }
  }
}

TEST(C3dReader, DecAndSgiFloatsFromTheirKnownBytes) {
  // 1.0 in VAX F_floating is the longword 0x00004080 (bytes 80 40 00 00), 0.5 is 00 40 00 00,
  // -2.0 is 00 C1 00 00; big-endian IEEE 1.0 is 3F 80 00 00. The header's frame rate (words
  // 11-12) carries them to the reader.
  struct Case {
    C3dProcessor p;
    std::array<uint8_t, 4> bytes;
    float value;
  };
  for (const Case& c : {Case{C3dProcessor::kDec, {0x80, 0x40, 0, 0}, 1.0f},
                        Case{C3dProcessor::kDec, {0x00, 0x40, 0, 0}, 0.5f},
                        Case{C3dProcessor::kDec, {0x00, 0xC1, 0, 0}, -2.0f},
                        Case{C3dProcessor::kSgi, {0x3F, 0x80, 0, 0}, 1.0f}}) {
    Spec s = ThreePoints(c.p, -0.25f);
    s.rate = 7;  // replaced below
    std::vector<uint8_t> b = Build(s);
    std::memcpy(&b[20], c.bytes.data(), 4);
    const std::string path = TempPath("known");
    WriteBytes(path, b);
    EXPECT_EQ(ReadC3d(path).header.frame_rate, c.value) << C3dProcessorName(c.p);
    fs::remove(path);
  }
}

TEST(C3dReader, UnitsAreConvertedToMillimetres) {
  for (const auto& [units, k] : std::vector<std::pair<std::string, double>>{
           {"m", 1000}, {"cm", 10}, {"mm", 1}, {"in", 25.4}}) {
    Spec s = ThreePoints(C3dProcessor::kIntel, -0.25f);
    s.units = units;
    const std::string path = TempPath("units");
    WriteBytes(path, Build(s));
    const C3dFile f = ReadC3d(path);
    EXPECT_EQ(f.units, units);
    EXPECT_EQ(f.to_mm, k);
    ExpectThreePoints(f, k, -0.25);
    fs::remove(path);
  }
  Spec s = ThreePoints(C3dProcessor::kIntel, -0.25f);
  s.units = "furlong";
  const std::string path = TempPath("badunits");
  WriteBytes(path, Build(s));
  ExpectError(path, {"POINT:UNITS", "furlong"});
  fs::remove(path);
}

TEST(C3dReader, LabelsBeyond255AndFirstFrameAndAnalog) {
  Spec s;
  s.scale = 1.0f;  // integer storage, with analog samples to skip
  s.first_frame = 41;
  s.analog_per_frame = 6;
  for (int i = 0; i < 300; ++i) s.labels.push_back("M" + std::to_string(i));
  for (int f = 0; f < 3; ++f) {
    s.frames.emplace_back();
    for (int i = 0; i < 300; ++i)
      s.frames.back().push_back({static_cast<float>(i), static_cast<float>(f), -1.0f,
                                 (i + f) % 7 == 0 ? -1.0f : Word(1, 2)});
  }
  const std::string path = TempPath("many");
  WriteBytes(path, Build(s));
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(f.points, 300);
  EXPECT_EQ(f.labels, s.labels);
  EXPECT_NE(f.Find("POINT", "LABELS2"), nullptr);
  EXPECT_EQ(f.first_frame, 41);
  EXPECT_EQ(f.analog_per_frame, 6);
  ASSERT_EQ(f.frames.size(), 3u);
  for (int fr = 0; fr < 3; ++fr)
    for (int i : {0, 1, 254, 255, 299}) {
      const C3dSample& x = f.frames[static_cast<size_t>(fr)][static_cast<size_t>(i)];
      ASSERT_EQ(x.valid, (i + fr) % 7 != 0) << fr << " " << i;
      if (x.valid) {
        EXPECT_EQ(x.position, Eigen::Vector3d(i, fr, -1)) << fr << " " << i;
      }
    }
  // Frame numbers carry over to yubi's frames, from 0.
  const MarkerRecording rec = ReadMarkerRecording(path);
  ASSERT_EQ(rec.frames.size(), 3u);
  EXPECT_EQ(rec.frames[0].frame, 40);
  EXPECT_EQ(rec.frames[2].timestamp_ns, std::llround(42 / 120.0 * 1e9));
  fs::remove(path);
}

TEST(C3dReader, BadFilesAreNamedWithThePlace) {
  const std::string path = TempPath("bad");
  const std::vector<uint8_t> good = Build(ThreePoints(C3dProcessor::kIntel, -0.25f));

  WriteBytes(path, std::vector<uint8_t>(good.begin(), good.begin() + 100));
  ExpectError(path, {"100 bytes", "shorter than a C3D header"});

  std::vector<uint8_t> b = good;
  b[1] = 'x';
  WriteBytes(path, b);
  ExpectError(path, {"byte 1", "not a C3D file"});

  WriteBytes(path, std::vector<uint8_t>(512 + 40, 0x50));  // a header, then a cut parameter section
  ExpectError(path, {"byte"});

  b = good;
  b[512 + 3] = 99;
  WriteBytes(path, b);
  ExpectError(path, {"byte 515", "processor type 99"});

  // The parameter section cut in the middle of a record.
  WriteBytes(path, std::vector<uint8_t>(good.begin(), good.begin() + 512 + 30));
  ExpectError(path, {"byte", "runs past the end of the file", "truncated"});

  // The data cut in the second frame: 3 points × 16 bytes a frame.
  const C3dFile f = [&] {
    WriteBytes(path, good);
    return ReadC3d(path);
  }();
  WriteBytes(path, std::vector<uint8_t>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(
                                                                         f.data_offset + 60)));
  ExpectError(path, {"byte " + std::to_string(f.data_offset + 48), "frame 2 of 2", "truncated"});
  C3dReadOptions o;
  o.allow_truncated = true;
  const C3dFile cut = ReadC3d(path, o);
  EXPECT_EQ(cut.frame_count, 1);
  EXPECT_EQ(cut.declared_frames, 2);
  // Cut before its first whole frame, it holds nothing: refused even so (its header's counts,
  // up to 65535 points, are not what a reader should build on).
  WriteBytes(path, std::vector<uint8_t>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(
                                                                         f.data_offset + 10)));
  EXPECT_THROW(ReadC3d(path, o), InputError);

  // A C3D without 3-D points reads as C3D but holds no markers.
  Spec none;
  none.frames.assign(4, {});
  WriteBytes(path, Build(none));
  EXPECT_EQ(ReadC3d(path).points, 0);
  ExpectError(path, {"POINT:USED is 0", "no 3-D points"}, /*markers=*/true);

  ExpectError(TempPath("absent"), {"cannot be opened"});
  fs::remove(path);
}

// ---------------------------------------------------------------------------------------------
// Real files written by Vicon Nexus, Qualisys QTM, NDI Optotrak, BTS and Kistler.

TEST(C3dReaderReal, ViconMeetsEzc3dsReferenceValues) {
  YUBI_REQUIRE_REAL_DATA(path, "ezc3d_testfiles/Vicon.c3d");
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(f.points, 51);
  EXPECT_EQ(f.scale, -0.01f);
  EXPECT_TRUE(f.float_storage);
  EXPECT_EQ(f.frame_rate, 100.0);
  EXPECT_EQ(f.frame_count, 580);
  EXPECT_EQ(f.analog_channels, 38);
  EXPECT_EQ(f.analog_rate, 2000.0);
  ASSERT_EQ(f.frames.size(), 580u);
  EXPECT_EQ(f.frames.front()[0].position.x(), 44.16278839111328);
  EXPECT_EQ(f.frames.back()[50].position.z(), 99.682586669921875);
  double sum = 0;
  for (const auto& frame : f.frames)
    for (const C3dSample& s : frame)
      if (s.valid) sum += s.position.x() + s.position.y() + s.position.z();
  EXPECT_NEAR(sum, 42506014.918278672, 1e-8);  // the printed precision
  std::printf("Vicon.c3d: x0 %.16g, z(last, 50) %.17g, sum %.17g\n",
              f.frames.front()[0].position.x(), f.frames.back()[50].position.z(), sum);
}

struct RealFile {
  const char* name;
  int points;
  int64_t frames;
  double rate;
  int64_t first_frame;
  int analog_channels;
  double analog_rate;
  const char* units;
  int64_t valid;  // valid point samples
};

TEST(C3dReaderReal, EveryFileReads) {
  // What each file's header and parameters say (Optotrak.c3d declares 1149 frames but holds 29
  // whole ones; the others hold all theirs).
  const RealFile files[] = {
      {"Vicon.c3d", 51, 580, 100, 1, 38, 2000, "mm", 29275},
      {"Qualisys.c3d", 55, 340, 200, 705, 69, 2000, "mm", 18700},
      {"Optotrak.c3d", 54, 29, 30, 1, 0, 0, "mm", 1507},
      {"BTS.c3d", 22, 675, 100, 1, 44, 1000, "mm", 7189},
      {"FP_Type1.c3d", 22, 634, 100, 1, 24, 200, "m", 13948},
      {"Kistler.c3d", 0, 3969, 60, 1, 16, 600, "mm", 0},
      {"C3DRotationExample.c3d", 0, 340, 85, 1, 0, 0, "mm", 0},
  };
  int read = 0;
  for (const RealFile& r : files) {
    SCOPED_TRACE(r.name);
    const std::string path = testing::RealDataPath(std::string("ezc3d_testfiles/") + r.name);
    if (path.empty()) continue;
    C3dReadOptions o;
    o.allow_truncated = std::string(r.name) == "Optotrak.c3d";
    const C3dFile f = ReadC3d(path, o);
    ++read;
    EXPECT_EQ(f.points, r.points);
    EXPECT_EQ(f.frame_count, r.frames);
    EXPECT_EQ(f.frame_rate, r.rate);
    EXPECT_EQ(f.first_frame, r.first_frame);
    EXPECT_EQ(f.analog_channels, r.analog_channels);
    EXPECT_EQ(f.analog_rate, r.analog_rate);
    EXPECT_EQ(f.units, r.units);
    EXPECT_EQ(f.declared_frames, o.allow_truncated ? 1149 : 0);
    int64_t valid = 0, samples = 0;
    for (const auto& frame : f.frames)
      for (const C3dSample& s : frame) {
        ++samples;
        if (!s.valid) continue;
        ++valid;
        // Every file is a capture of a person or a lab object: within 5 m of its origin.
        ASSERT_LT(s.position.cwiseAbs().maxCoeff(), 5000.0) << f.labels[0];
        ASSERT_GE(s.residual, 0.0);
      }
    EXPECT_EQ(valid, r.valid);
    std::printf(
        "%-24s %-5s %3d points %5lld frames %5g Hz, first %lld, %d analog at %g Hz, "
        "%s, %lld of %lld samples valid\n",
        r.name, C3dProcessorName(f.processor), f.points, static_cast<long long>(f.frame_count),
        f.frame_rate, static_cast<long long>(f.first_frame), f.analog_channels, f.analog_rate,
        f.units.c_str(), static_cast<long long>(valid), static_cast<long long>(samples));
  }
  if (read == 0) GTEST_SKIP() << "no real C3D file found";
  EXPECT_EQ(read, 7);
}

TEST(C3dReaderReal, TruncatedOptotrakIsNamed) {
  YUBI_REQUIRE_REAL_DATA(path, "ezc3d_testfiles/Optotrak.c3d");
  ExpectError(path, {"byte 28640", "frame 30 of 1149", "truncated"});
}

// C3D → yubi → C3D (tracking/c3d_writer) → yubi: positions bit for bit (float), the same gaps,
// labels, rate and cameras; residuals within half a unit of the new file's scale. yubi writes
// C3D from frame 1, so a file that starts later reads back with its frames counted from 0.
TEST(C3dReaderReal, RoundTripThroughYubiLosesNothing) {
  int tried = 0;
  for (const char* name : {"Vicon.c3d", "Qualisys.c3d", "BTS.c3d", "FP_Type1.c3d"}) {
    SCOPED_TRACE(name);
    const std::string path = testing::RealDataPath(std::string("ezc3d_testfiles/") + name);
    if (path.empty()) continue;
    ++tried;
    const C3dFile a = ReadC3d(path);
    const MarkerRecording rec = ReadMarkerRecording(path);
    const std::string out = TempPath("roundtrip");
    const MarkerWriteReport w = WriteMarkerRecording(out, rec);
    EXPECT_EQ(w.points_left_out, 0);
    const C3dFile b = ReadC3d(out);
    EXPECT_EQ(b.points, a.points);
    EXPECT_EQ(b.frame_count, a.frame_count);
    EXPECT_EQ(b.frame_rate, a.frame_rate);
    // C3D labels hold no spaces (BTS and FP_Type1 have them): they become '_'.
    std::vector<std::string> labels = rec.labels;
    for (std::string& l : labels) std::replace(l.begin(), l.end(), ' ', '_');
    EXPECT_EQ(w.labels, labels);
    EXPECT_EQ(b.labels, labels);
    const double unit = std::fabs(b.scale);
    int64_t samples = 0, gaps = 0, exact = 0;
    double worst_residual = 0;
    for (size_t f = 0; f < a.frames.size(); ++f)
      for (size_t p = 0; p < a.frames[f].size(); ++p) {
        const C3dSample& x = a.frames[f][p];
        const C3dSample& y = b.frames[f][p];
        ++samples;
        ASSERT_EQ(x.valid, y.valid) << f << " " << p;
        if (!x.valid) {
          ++gaps;
          continue;
        }
        // Millimetres as floats (a file in metres is written in millimetres).
        const Eigen::Vector3f px = x.position.cast<float>(), py = y.position.cast<float>();
        ASSERT_EQ(px, py) << f << " " << p;
        ++exact;
        ASSERT_EQ(x.camera_mask, y.camera_mask);
        ASSERT_EQ(x.residual == 0, y.residual == 0) << f << " " << p;
        worst_residual = std::max(worst_residual, std::fabs(x.residual - y.residual));
      }
    EXPECT_LE(worst_residual, unit / 2 + 1e-6);
    // And once more: yubi's own file reads back as it was written.
    const MarkerRecording again = ReadMarkerRecording(out);
    ASSERT_EQ(again.frames.size(), rec.frames.size());
    for (size_t f = 0; f < rec.frames.size(); ++f) {
      ASSERT_EQ(again.frames[f].frame - again.frames[0].frame,
                rec.frames[f].frame - rec.frames[0].frame);
      ASSERT_EQ(again.frames[f].points.size(), rec.frames[f].points.size());
    }
    std::printf(
        "%s round trip: %lld samples, %lld gaps kept, %lld valid positions bit for bit, "
        "residuals within %.4g mm (unit %.4g mm)\n",
        name, static_cast<long long>(samples), static_cast<long long>(gaps),
        static_cast<long long>(exact), worst_residual, unit);
    fs::remove(out);
  }
  if (tried == 0) GTEST_SKIP() << "no real C3D file found";
}

}  // namespace
}  // namespace yubi
