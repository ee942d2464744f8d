#include "tracking/markers_csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "util/error.h"

namespace yubi {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("yubi_markers_csv_" + name)).string();
}

std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = TempPath(name);
  std::ofstream(path) << text;
  return path;
}

std::string ReadError(const std::string& path) {
  try {
    ReadMarkersCsv(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::vector<MarkerFrame> SampleFrames() {
  std::vector<MarkerFrame> frames(2);
  frames[0].frame = 7;
  frames[0].timestamp_ns = 1000000;
  frames[0].points.push_back({"J1", {0.1, 80.25, -3.0000000000000004}, 0.11, 4, false});
  frames[0].points.push_back({"unlabeled", {1e-7, -2.5, 3}, 0.3, 2, false});
  frames[0].points.push_back({"J9", {-10, 20, 1.0 / 3.0}, std::nan(""), 0, true});
  frames[1].frame = 8;
  frames[1].timestamp_ns = 9333333;
  frames[1].points.push_back({"J6", {0, 0, 0}, 0.05, 6, false});
  return frames;
}

TEST(MarkersCsv, RoundTripIsExact) {
  const std::string path = TempPath("roundtrip.csv");
  MarkersCsvOptions options;
  options.filled_column = true;
  const auto frames = SampleFrames();
  WriteMarkersCsv(path, frames, options);
  const auto back = ReadMarkersCsv(path);
  ASSERT_EQ(back.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(back[i].frame, frames[i].frame);
    EXPECT_EQ(back[i].timestamp_ns, frames[i].timestamp_ns);
    ASSERT_EQ(back[i].points.size(), frames[i].points.size());
    for (size_t k = 0; k < frames[i].points.size(); ++k) {
      const MarkerPoint& a = frames[i].points[k];
      const MarkerPoint& b = back[i].points[k];
      EXPECT_EQ(a.label, b.label);
      EXPECT_EQ(a.position, b.position);  // bit for bit
      EXPECT_EQ(std::isnan(a.residual_mm), std::isnan(b.residual_mm));
      if (!std::isnan(a.residual_mm)) {
        EXPECT_EQ(a.residual_mm, b.residual_mm);
      }
      EXPECT_EQ(a.cameras, b.cameras);
      EXPECT_EQ(a.filled, b.filled);
    }
  }
}

TEST(MarkersCsv, HeaderWithoutOptionalColumns) {
  const std::string path = TempPath("minimal.csv");
  MarkersCsvOptions options;
  options.quality_columns = false;
  options.source_column = false;
  WriteMarkersCsv(path, SampleFrames(), options);
  std::ifstream in(path);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "frame,timestamp_ns,label,x,y,z");
  const auto back = ReadMarkersCsv(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_TRUE(std::isnan(back[0].points[0].residual_mm));
  EXPECT_EQ(back[0].points[0].cameras, 0);
}

TEST(MarkersCsv, SourceSaysWhereEachPointCameFrom) {
  const std::string path = TempPath("source.csv");
  auto frames = SampleFrames();
  frames[1].points.push_back({"J3", {1, 2, 3}, std::nan(""), 0, true});
  frames[1].points.back().source = PointSource::kModel;
  WriteMarkersCsv(path, frames);
  std::ifstream in(path);
  std::string header, row;
  std::getline(in, header);
  EXPECT_EQ(header, "frame,timestamp_ns,label,x,y,z,residual_mm,cameras,source");
  const auto back = ReadMarkersCsv(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].points[0].source, PointSource::kMeasured);
  EXPECT_FALSE(back[0].points[0].filled);
  EXPECT_EQ(back[0].points[2].source, PointSource::kPredicted);  // filled by the tracker
  EXPECT_TRUE(back[0].points[2].filled);
  EXPECT_EQ(back[1].points[1].source, PointSource::kModel);
  EXPECT_TRUE(back[1].points[1].filled);

  const std::string head = "frame,timestamp_ns,label,x,y,z,filled,source\n";
  EXPECT_NE(ReadError(WriteText("src1.csv", head + "0,0,J1,1,2,3,0,guess\n"))
                .find("src1.csv:2: source: expected measured, predicted or model, got 'guess'"),
            std::string::npos);
  EXPECT_NE(ReadError(WriteText("src2.csv", head + "0,0,J1,1,2,3,0,model\n"))
                .find("src2.csv:2: source: 'model' contradicts filled 0"),
            std::string::npos);
}

TEST(MarkersCsv, ExtraColumnsAreIgnored) {
  const auto path = WriteText("extra.csv",
                              "frame,timestamp_ns,label,x,y,z,residual_mm,cameras,colour\n"
                              "0,0,J2,1,2,3,0.5,3,red\n"
                              "0,0,J3,4,5,6,,2,blue\n");
  const auto frames = ReadMarkersCsv(path);
  ASSERT_EQ(frames.size(), 1u);
  ASSERT_EQ(frames[0].points.size(), 2u);
  EXPECT_EQ(frames[0].points[1].position, Eigen::Vector3d(4, 5, 6));
  EXPECT_TRUE(std::isnan(frames[0].points[1].residual_mm));
  EXPECT_EQ(frames[0].points[1].cameras, 2);
}

TEST(MarkersCsv, BadRowsNameFileAndLine) {
  const std::string head = "frame,timestamp_ns,label,x,y,z,residual_mm,cameras,filled\n";
  const std::string good = "0,0,J1,1,2,3,0.1,2,0\n";
  struct Case {
    std::string row;
    std::string expect;
  } cases[] = {
      {"0,0,J2,1,abc,3,0.1,2,0\n", "y: expected a number, got 'abc'"},
      {"0,0,J2,1,2,nan,0.1,2,0\n", "z: expected a number"},
      {"x,0,J2,1,2,3,0.1,2,0\n", "frame: expected a whole number"},
      {"-1,0,J2,1,2,3,0.1,2,0\n", "frame: must not be negative"},
      {"0,0,,1,2,3,0.1,2,0\n", "label: empty"},
      {"0,0,J2,1,2,3,0.1,-2,0\n", "cameras: expected a camera count"},
      {"0,0,J2,1,2,3,0.1,2,yes\n", "filled: expected 0 or 1"},
      {"0,0,J2,1,2,3\n", "expected 9 fields, got 6"},
      {"0,0,J1,1,2,3,0.1,2,0\n", "J1 appears twice in frame 0"},
      {"0,5,J2,1,2,3,0.1,2,0\n", "frame 0 has two timestamps"},
  };
  for (const Case& c : cases) {
    const auto path = WriteText("bad.csv", head + good + c.row);
    const std::string err = ReadError(path);
    EXPECT_NE(err.find(path + ":3: "), std::string::npos) << c.row << " -> " << err;
    EXPECT_NE(err.find(c.expect), std::string::npos) << c.row << " -> " << err;
  }
}

TEST(MarkersCsv, FramesOutOfOrderRejected) {
  const auto path = WriteText("order.csv",
                              "frame,timestamp_ns,label,x,y,z\n"
                              "1,10,J1,1,2,3\n"
                              "2,20,J1,1,2,3\n"
                              "1,10,J2,1,2,3\n");
  const std::string err = ReadError(path);
  EXPECT_NE(err.find(path + ":4: frame 1 after frame 2"), std::string::npos) << err;
}

TEST(MarkersCsv, WrongHeaderRejected) {
  const auto path = WriteText("header.csv", "frame,label,x,y,z\n0,J1,1,2,3\n");
  const std::string err = ReadError(path);
  EXPECT_NE(err.find(path + ":1: header must start with 'frame,timestamp_ns,label,x,y,z'"),
            std::string::npos)
      << err;
  EXPECT_NE(ReadError(TempPath("does_not_exist.csv")).find("cannot be read"), std::string::npos);
}

TEST(MarkersCsv, AnyLabelTwiceInAFrameIsRefused) {
  // A glove set's label twice is refused as a J label is; "unlabeled" points are many.
  const auto path = WriteText("twice.csv",
                              "frame,timestamp_ns,label,x,y,z\n0,0,RIndexTip,1,2,3\n"
                              "0,0,unlabeled,4,5,6\n0,0,unlabeled,7,8,9\n0,0,RIndexTip,1,2,4\n");
  EXPECT_NE(ReadError(path).find("RIndexTip appears twice in frame 0"), std::string::npos);
  const auto ok = WriteText("once.csv",
                            "frame,timestamp_ns,label,x,y,z\n0,0,RIndexTip,1,2,3\n"
                            "0,0,unlabeled,4,5,6\n0,0,unlabeled,7,8,9\n1,1,RIndexTip,1,2,4\n");
  const std::vector<MarkerFrame> frames = ReadMarkersCsv(ok);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].points.size(), 3u);
  EXPECT_EQ(frames[1].points[0].label, "RIndexTip");
}

}  // namespace
}  // namespace yubi
