#include "tracking/c3d_writer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "tracking/c3d_reader.h"
#include "util/error.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using Frames = std::vector<std::vector<C3dPoint>>;

std::string TempPath(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("yubi_c3d_" + name + "_" + std::to_string(getpid()) + ".c3d");
  fs::remove(p);
  return p.string();
}

std::vector<std::string> JointLabels() {
  std::vector<std::string> labels;
  for (int i = 1; i <= 9; ++i) labels.push_back("J" + std::to_string(i));
  return labels;
}

std::vector<std::string> JointDescriptions() {
  return {"index tip", "index DIP", "index PIP", "index MP", "thumb CM",
          "wrist",     "thumb MP",  "thumb IP",  "thumb tip"};
}

// Hand-sized positions, sub-millimetre residuals, a few missing points.
Frames RandomFrames(int n, int points, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coord(-400.0f, 400.0f);
  std::uniform_real_distribution<float> residual(0.02f, 2.0f);
  std::uniform_int_distribution<int> mask(0, 255);
  std::bernoulli_distribution missing(0.1);
  Frames frames(n, std::vector<C3dPoint>(points));
  for (auto& frame : frames)
    for (C3dPoint& p : frame) {
      p.valid = !missing(rng);
      p.pos = {coord(rng), coord(rng), coord(rng)};  // kept for missing points: must not be written
      p.residual_mm = residual(rng);
      p.camera_mask = static_cast<uint8_t>(mask(rng));
    }
  return frames;
}

C3dWriteOptions JointOptions() {
  C3dWriteOptions o;
  o.frame_rate = 240;
  o.labels = JointLabels();
  o.descriptions = JointDescriptions();
  return o;
}

size_t Blocks(size_t bytes) { return (bytes + 511) / 512; }

// The reader (tracking/c3d_reader.*) shares no code with the writer: a misreading of the format
// in one is not mirrored in the other.
const C3dParameter& Get(const C3dFile& f, const std::string& group, const std::string& name) {
  const C3dParameter* p = f.Find(group, name);
  if (!p) throw std::runtime_error("no parameter " + group + ":" + name);
  return *p;
}
bool HasGroup(const C3dFile& f, const std::string& name) {
  for (const C3dGroup& g : f.groups)
    if (g.name == name) return true;
  return false;
}
std::vector<int> Ints(const C3dParameter& p) {
  EXPECT_EQ(p.type, 2) << p.name;
  return std::vector<int>(p.values.begin(), p.values.end());
}
std::vector<unsigned> UInts(const C3dParameter& p) {  // 16-bit integers read as unsigned
  EXPECT_EQ(p.type, 2) << p.name;
  std::vector<unsigned> v;
  for (double x : p.values) v.push_back(static_cast<unsigned>(x < 0 ? x + 65536 : x));
  return v;
}
std::vector<float> Floats(const C3dParameter& p) {
  EXPECT_EQ(p.type, 4) << p.name;
  return std::vector<float>(p.values.begin(), p.values.end());
}
std::string String(const C3dParameter& p) {
  const auto v = p.Strings();
  return v.empty() ? std::string() : v[0];
}
int DataStart(const C3dFile& f) { return static_cast<int>(f.data_offset / 512 + 1); }
std::array<float, 3> Xyz(const C3dSample& s) {
  return {static_cast<float>(s.position.x()), static_cast<float>(s.position.y()),
          static_cast<float>(s.position.z())};
}
int ResidualByte(const C3dSample& s) { return s.residual_word & 0xFF; }

TEST(C3dWriter, HeaderFollowsTheSpec) {
  const std::string path = TempPath("header");
  WriteC3d(path, JointOptions(), RandomFrames(100, 9, 1));
  const C3dFile f = ReadC3d(path);
  const C3dHeader& h = f.header;
  EXPECT_EQ(h.parameter_block, 2);
  EXPECT_EQ(h.format_key, 0x50);
  EXPECT_EQ(f.processor, C3dProcessor::kIntel);
  EXPECT_EQ(h.points, 9);
  EXPECT_EQ(h.analog_per_frame, 0);
  EXPECT_EQ(h.first_frame, 1);
  EXPECT_EQ(h.last_frame, 100);
  EXPECT_LT(h.scale, 0.0f);
  EXPECT_EQ(h.scale, f.scale);
  EXPECT_EQ(h.data_start, DataStart(f));
  EXPECT_EQ(h.data_start, 2 + f.parameter_blocks);
  EXPECT_EQ(h.analog_samples, 0);
  EXPECT_EQ(h.frame_rate, 240.0f);
  EXPECT_EQ(h.label_range_key, 0);  // no label and range section
  EXPECT_EQ(h.event_label_key, 12345);
  EXPECT_EQ(h.events, 0);
  // Whole blocks: header, parameters, data.
  EXPECT_EQ(f.file_bytes, (DataStart(f) - 1) * 512 + Blocks(100 * 9 * 16) * 512);
  fs::remove(path);
}

TEST(C3dWriter, ParametersDescribeThePoints) {
  const std::string path = TempPath("params");
  WriteC3d(path, JointOptions(), RandomFrames(100, 9, 2));
  const C3dFile f = ReadC3d(path);
  for (const char* g : {"POINT", "ANALOG", "TRIAL", "MANUFACTURER"})
    EXPECT_TRUE(HasGroup(f, g)) << g;

  EXPECT_EQ(Ints(Get(f, "POINT", "USED")), std::vector<int>{9});
  EXPECT_EQ(Get(f, "POINT", "FRAMES").type, 2);
  EXPECT_EQ(UInts(Get(f, "POINT", "FRAMES")), std::vector<unsigned>{100});
  EXPECT_EQ(f.Find("POINT", "LONG_FRAMES"), nullptr);
  EXPECT_EQ(Get(f, "POINT", "SCALE").type, 4);
  EXPECT_LT(f.scale, 0.0f);
  EXPECT_EQ(f.frame_rate, 240.0);
  EXPECT_EQ(f.units, "mm");
  EXPECT_EQ(f.points, 9);

  const C3dParameter& labels = Get(f, "POINT", "LABELS");
  EXPECT_EQ(labels.type, -1);
  EXPECT_EQ(labels.dims, (std::vector<int>{32, 9}));
  EXPECT_EQ(f.labels, JointLabels());
  EXPECT_EQ(Get(f, "POINT", "DESCRIPTIONS").dims, (std::vector<int>{32, 9}));
  EXPECT_EQ(f.descriptions, JointDescriptions());

  EXPECT_EQ(Ints(Get(f, "ANALOG", "USED")), std::vector<int>{0});
  EXPECT_NE(f.Find("ANALOG", "RATE"), nullptr);
  EXPECT_EQ(UInts(Get(f, "TRIAL", "ACTUAL_START_FIELD")), (std::vector<unsigned>{1, 0}));
  EXPECT_EQ(UInts(Get(f, "TRIAL", "ACTUAL_END_FIELD")), (std::vector<unsigned>{100, 0}));
  EXPECT_EQ(String(Get(f, "MANUFACTURER", "COMPANY")), "yubi");
  EXPECT_EQ(String(Get(f, "MANUFACTURER", "SOFTWARE")), "yubi");
  EXPECT_FALSE(String(Get(f, "MANUFACTURER", "VERSION_LABEL")).empty());
  EXPECT_EQ(f.first_frame, 1);
  EXPECT_EQ(f.frame_count, 100);
  fs::remove(path);
}

TEST(C3dWriter, VersionLabelAndMissingDescriptions) {
  const std::string path = TempPath("version");
  C3dWriteOptions o = JointOptions();
  o.descriptions.clear();
  o.version_label = "1.2.3";
  WriteC3d(path, o, RandomFrames(3, 9, 3));
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(String(Get(f, "MANUFACTURER", "VERSION_LABEL")), "1.2.3");
  EXPECT_EQ(f.descriptions, std::vector<std::string>(9, ""));
  fs::remove(path);
}

TEST(C3dWriter, DataReadsBackAsWritten) {
  const std::string path = TempPath("data");
  const Frames frames = RandomFrames(200, 9, 4);
  WriteC3d(path, JointOptions(), frames);
  const C3dFile f = ReadC3d(path);
  ASSERT_EQ(f.frames.size(), frames.size());
  const float unit = static_cast<float>(std::fabs(f.scale));
  int invalid = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    ASSERT_EQ(f.frames[i].size(), 9u);
    for (size_t p = 0; p < 9; ++p) {
      const C3dPoint& w = frames[i][p];
      const C3dSample& r = f.frames[i][p];
      ASSERT_EQ(r.valid, w.valid) << "frame " << i << " point " << p;
      if (!w.valid) {
        ++invalid;
        // The spec's missing point: residual word -1, coordinates zero.
        EXPECT_EQ(r.residual_word, -1);
        EXPECT_EQ(r.residual, -1.0);
        EXPECT_EQ(Xyz(r), (std::array<float, 3>{0, 0, 0}));
        continue;
      }
      EXPECT_EQ(Xyz(r), (std::array<float, 3>{w.pos.x(), w.pos.y(), w.pos.z()}));
      EXPECT_EQ(r.camera_mask, w.camera_mask & 0x7F);
      EXPECT_GE(ResidualByte(r), 1);
      EXPECT_NEAR(r.residual, w.residual_mm, unit / 2 + 1e-6f);
    }
  }
  EXPECT_GT(invalid, 0);
  fs::remove(path);
}

TEST(C3dWriter, ResidualWordEdgeCases) {
  const std::string path = TempPath("residual");
  C3dWriteOptions o;
  o.frame_rate = 100;
  o.labels = {"A", "B", "C", "D"};
  Frames frames(1, std::vector<C3dPoint>(4));
  frames[0][0] = {{10, 20, 30}, 0.0f, 0xFF, true};  // not measured; 8th camera bit dropped
  frames[0][1] = {{-5, 0, 5}, 1e-6f, 0x01, true};   // tiny but measured
  frames[0][2] = {{1, 2, 3}, 50.0f, 0x40, true};    // large: the scale widens to keep it
  frames[0][3] = {{7, 8, 9}, 0.5f, 0x7F, false};    // missing
  WriteC3d(path, o, frames);
  const C3dFile f = ReadC3d(path);
  const auto& s = f.frames.at(0);
  EXPECT_TRUE(s[0].valid);
  EXPECT_EQ(s[0].camera_mask, 0x7F);
  EXPECT_EQ(ResidualByte(s[0]), 0);
  EXPECT_EQ(s[1].camera_mask, 0x01);
  EXPECT_EQ(ResidualByte(s[1]), 1);
  EXPECT_EQ(s[2].camera_mask, 0x40);
  EXPECT_LE(ResidualByte(s[2]), 255);
  EXPECT_NEAR(s[2].residual, 50.0f, std::fabs(f.scale) / 2 + 1e-4f);
  EXPECT_FALSE(s[3].valid);
  EXPECT_EQ(Xyz(s[3]), (std::array<float, 3>{0, 0, 0}));
  fs::remove(path);
}

TEST(C3dWriter, ModelFilledJointsAreStoredAsNotMeasured) {
  MarkerFrame m;
  m.points.push_back({"J1", {1, 2, 3}, 0.02, 3, false, PointSource::kMeasured, 0x07});
  m.points.push_back({"J3", {4, 5, 6}, std::nan(""), 0, true, PointSource::kModel, 0});
  m.points.push_back({"J6", {7, 8, 9}, std::nan(""), 2, false, PointSource::kMeasured, 0x03});
  m.points.push_back({"unlabeled", {0, 0, 0}, 0.1, 2, false, PointSource::kMeasured, 0x03});
  const std::vector<C3dPoint> row = MarkerPointsForC3d(m, JointLabels());
  ASSERT_EQ(row.size(), 9u);
  const std::string path = TempPath("filled");
  WriteC3d(path, JointOptions(), Frames{row});
  const C3dFile f = ReadC3d(path);
  const auto& s = f.frames.at(0);
  EXPECT_TRUE(s[0].valid);
  EXPECT_GE(ResidualByte(s[0]), 1);  // measured
  EXPECT_EQ(s[0].camera_mask, 0x07);
  EXPECT_TRUE(s[2].valid);           // J3: filled by the model
  EXPECT_EQ(ResidualByte(s[2]), 0);  // the spec's "not measured"
  EXPECT_EQ(s[2].camera_mask, 0);
  EXPECT_EQ(Xyz(s[2]), (std::array<float, 3>{4, 5, 6}));
  EXPECT_TRUE(s[5].valid);
  EXPECT_GE(ResidualByte(s[5]), 1);  // measured, residual unknown: still measured
  for (int j : {1, 3, 4, 6, 7, 8}) EXPECT_FALSE(s[static_cast<size_t>(j)].valid) << j;
  fs::remove(path);
}

TEST(C3dWriter, ScaleFollowsTheLargestCoordinate) {
  const std::string path = TempPath("scale");
  C3dWriteOptions o;
  o.frame_rate = 120;
  o.labels = {"J1"};
  Frames frames(2, std::vector<C3dPoint>(1));
  frames[0][0] = {{1600, 0, 0}, 0.3f, 0x03, true};
  frames[1][0] = {{0, -200, 10}, 0.2f, 0x03, true};
  WriteC3d(path, o, frames);
  const C3dFile f = ReadC3d(path);
  EXPECT_NEAR(f.scale, -1600.0f / 32000.0f, 1e-6f);
  EXPECT_EQ(f.header.scale, f.scale);
  fs::remove(path);
}

TEST(C3dWriter, FrameCountsBeyondSixteenBitsUseTrialAndLongFrames) {
  const std::string path = TempPath("long");
  const int n = 70000;
  Frames frames(n, std::vector<C3dPoint>(9));
  for (int i = 0; i < n; ++i)
    for (int p = 0; p < 9; ++p)
      frames[i][p] = {{static_cast<float>(i % 1000), static_cast<float>(p), 1.5f},
                      0.25f,
                      0x3F,
                      (i + p) % 97 != 0};
  WriteC3d(path, JointOptions(), frames);
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(f.header.first_frame, 1);
  EXPECT_EQ(f.header.last_frame, 65535);
  EXPECT_EQ(UInts(Get(f, "POINT", "FRAMES")), std::vector<unsigned>{65535});
  EXPECT_EQ(Floats(Get(f, "POINT", "LONG_FRAMES")), std::vector<float>{70000.0f});
  EXPECT_EQ(UInts(Get(f, "TRIAL", "ACTUAL_END_FIELD")),
            (std::vector<unsigned>{70000 & 0xFFFF, 70000 >> 16}));
  ASSERT_EQ(f.frame_count, n);
  ASSERT_EQ(f.frames.size(), static_cast<size_t>(n));
  for (int i : {0, 65534, 65535, 65536, n - 1})
    for (int p = 0; p < 9; ++p) {
      const C3dSample& s = f.frames[i][p];
      ASSERT_EQ(s.valid, frames[i][p].valid) << i << " " << p;
      if (s.valid) {
        EXPECT_EQ(Xyz(s)[0], static_cast<float>(i % 1000));
        EXPECT_EQ(Xyz(s)[1], static_cast<float>(p));
        EXPECT_EQ(s.camera_mask, 0x3F);
      }
    }
  EXPECT_EQ(f.file_bytes, (DataStart(f) - 1) * 512 + Blocks(size_t{70000} * 9 * 16) * 512);
  fs::remove(path);
}

TEST(C3dWriter, FrameCountsAbove32767AreUnsigned) {
  const std::string path = TempPath("unsigned");
  C3dWriteOptions o;
  o.frame_rate = 500;
  o.labels = {"J1"};
  Frames frames(40000, std::vector<C3dPoint>(1, C3dPoint{{1, 2, 3}, 0.1f, 1, true}));
  WriteC3d(path, o, frames);
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(f.header.last_frame, 40000);
  EXPECT_EQ(UInts(Get(f, "POINT", "FRAMES")), std::vector<unsigned>{40000});
  EXPECT_EQ(f.Find("POINT", "LONG_FRAMES"), nullptr);
  EXPECT_EQ(f.frame_count, 40000);
  fs::remove(path);
}

TEST(C3dWriter, EmptyRecording) {
  const std::string path = TempPath("empty");
  WriteC3d(path, JointOptions(), {});
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(f.frame_count, 0);
  EXPECT_EQ(f.labels, JointLabels());
  EXPECT_EQ(f.file_bytes, (DataStart(f) - 1) * 512u);
  fs::remove(path);
}

TEST(C3dWriter, MoreThan255PointsContinueInLabels2) {
  const std::string path = TempPath("many");
  C3dWriteOptions o;
  o.frame_rate = 60;
  for (int i = 0; i < 300; ++i) o.labels.push_back("M" + std::to_string(i));
  Frames frames(2, std::vector<C3dPoint>(300));
  for (int p = 0; p < 300; ++p) frames[1][p] = {{static_cast<float>(p), 0, 0}, 0.1f, 0, true};
  WriteC3d(path, o, frames);
  const C3dFile f = ReadC3d(path);
  EXPECT_EQ(f.header.points, 300);
  EXPECT_EQ(Get(f, "POINT", "LABELS").dims, (std::vector<int>{32, 255}));
  EXPECT_EQ(Get(f, "POINT", "LABELS2").dims, (std::vector<int>{32, 45}));
  EXPECT_EQ(Get(f, "POINT", "DESCRIPTIONS2").dims, (std::vector<int>{32, 45}));
  EXPECT_EQ(f.labels, o.labels);
  EXPECT_FALSE(f.frames[0][299].valid);
  EXPECT_EQ(Xyz(f.frames[1][299])[0], 299.0f);
  fs::remove(path);
}

void ExpectInputError(const std::string& path, const C3dWriteOptions& o, const Frames& frames,
                      const std::string& fragment) {
  try {
    WriteC3d(path, o, frames);
    ADD_FAILURE() << "no error for: " << fragment;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(path), std::string::npos) << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
  EXPECT_FALSE(fs::exists(path)) << "bad input must not create " << path;
}

TEST(C3dWriter, BadInputIsRejectedBeforeWriting) {
  const std::string path = TempPath("bad");
  const Frames ok = RandomFrames(5, 9, 5);
  C3dWriteOptions o = JointOptions();

  o.labels.clear();
  ExpectInputError(path, o, {}, "at least one point label");

  o = JointOptions();
  Frames short_frame = ok;
  short_frame[3].pop_back();
  ExpectInputError(path, o, short_frame, "frame 3 has 8 points");

  o = JointOptions();
  o.labels[2] = std::string(33, 'X');
  ExpectInputError(path, o, ok, "1 to 32 characters");
  o.labels[2] = "";
  ExpectInputError(path, o, ok, "1 to 32 characters");
  o.labels[2] = "J 3";
  ExpectInputError(path, o, ok, "without spaces");
  o.labels[2] = "J1";
  ExpectInputError(path, o, ok, "given twice");

  o = JointOptions();
  o.descriptions.pop_back();
  ExpectInputError(path, o, ok, "8 descriptions for 9 labels");
  o = JointOptions();
  o.descriptions[0] = std::string(40, 'd');
  ExpectInputError(path, o, ok, "longer than 32");

  for (double rate : {0.0, -60.0, std::nan(""), 1e300}) {
    o = JointOptions();
    o.frame_rate = rate;
    ExpectInputError(path, o, ok, "frame rate");
  }

  o = JointOptions();
  Frames bad = ok;
  bad[1][4] = {{0, std::nanf(""), 0}, 0.1f, 1, true};
  ExpectInputError(path, o, bad, "frame 1 point J5: non-finite position");
  bad = ok;
  bad[2][0] = {{0, 0, 0}, -0.5f, 1, true};
  ExpectInputError(path, o, bad, "residual");

  // A missing point's contents are ignored, however odd.
  bad = ok;
  bad[1][4] = {{0, std::nanf(""), 0}, -3.0f, 1, false};
  WriteC3d(path, o, bad);
  EXPECT_FALSE(ReadC3d(path).frames[1][4].valid);
  fs::remove(path);
}

TEST(C3dWriter, UnwritableFileIsNamed) {
  const std::string path = "/nonexistent-yubi-dir/out.c3d";
  try {
    WriteC3d(path, JointOptions(), RandomFrames(2, 9, 6));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace yubi
