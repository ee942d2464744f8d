// `yubi detect` and `yubi calibrate mask` as a user runs them: on real IR camera frames by others
// (the LED counts their description gives), on a synthetic recording's video (the markers its
// ground truth says the camera sees), and bad input refused with a clear error.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "tests/cli_util.h"
#include "util/testing/real_data.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::Configs;
using testing::RunCommand;
using testing::Yubi;

class DetectCli : public testing::TempDirTest {
 protected:
  // Rows per image of a detect CSV; checks its header.
  std::map<std::string, int> RowsPerImage(const std::string& csv) {
    std::ifstream in(csv);
    std::string line;
    std::getline(in, line);
    EXPECT_EQ(line.rfind("image,x,y,area,peak,", 0), 0u) << line;
    std::map<std::string, int> rows;
    while (std::getline(in, line)) ++rows[line.substr(0, line.find(','))];
    return rows;
  }
};

TEST_F(DetectCli, RealIrFramesGiveTheirLedCounts) {
  YUBI_REQUIRE_REAL_DATA(frames, "ir_frames");
  const std::string out = (dir_ / "blobs.csv").string();
  const auto r = RunCommand(Yubi() + " detect --images " + frames + " --out " + out +
                            " --annotate " + (dir_ / "annotated").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = RowsPerImage(out);
  EXPECT_EQ(rows.at("2_markers_diff_01.png"), 7) << r.output;
  EXPECT_EQ(rows.at("2_markers_same_01.png"), 8) << r.output;
  EXPECT_EQ(rows.at("image_15.png"), 4) << r.output;
  EXPECT_EQ(rows.at("image_17.png"), 4) << r.output;
  EXPECT_EQ(rows.at("f111_cam1_detect_fail.png"), 4) << r.output;  // four LEDs, blooming into one
  EXPECT_NE(r.output.find("image_17.png: 4 blobs (threshold"), std::string::npos) << r.output;
  for (const char* f : {"2_markers_diff_01.png", "image_15.png", "f111_cam1_detect_fail.png"})
    EXPECT_TRUE(fs::exists(dir_ / "annotated" / f)) << f;
}

TEST_F(DetectCli, VideoFramesGiveTheMarkersTheCameraSees) {
  const std::string rec = (dir_ / "rec").string();
  auto r = RunCommand(Yubi() + " synth --config " + Configs() +
                      "/demo.yaml --motion grasp --seconds 0.1 --video raw --out " + rec);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The markers cam0 sees in each frame, from the ground truth.
  std::map<std::string, int> seen;
  {
    std::ifstream in(rec + "/ground_truth.csv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::vector<std::string> f;
      std::string item;
      while (std::getline(ss, item, ',')) f.push_back(item);
      if (f.size() < 7 || f[2][0] != 'J') continue;
      std::set<std::string> cams;
      std::stringstream cs(f[6]);
      while (std::getline(cs, item, ';')) cams.insert(item);
      if (cams.count("cam0")) ++seen[f[0]];
    }
  }
  ASSERT_FALSE(seen.empty());
  const std::string out = (dir_ / "blobs.csv").string();
  r = RunCommand(Yubi() + " detect --video " + rec + "/cam0.avi --config " + Configs() +
                 "/demo.yaml --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto rows = RowsPerImage(out);
  int frames = 0, right = 0;
  for (const auto& [frame, n] : seen) {
    ++frames;
    right += rows.count(frame) && rows.at(frame) >= n;  // strays add, they never take away
  }
  EXPECT_GE(right, frames * 9 / 10) << r.output;
}

TEST_F(DetectCli, BadInputIsRefusedClearly) {
  const std::string out = (dir_ / "o.csv").string();
  auto r = RunCommand(Yubi() + " detect --out " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--images"), std::string::npos) << r.output;
  fs::create_directories(dir_ / "empty");
  r = RunCommand(Yubi() + " detect --images " + (dir_ / "empty").string() + " --out " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("no image files"), std::string::npos) << r.output;
  fs::create_directories(dir_ / "bad");
  std::ofstream(dir_ / "bad" / "frame.png") << "not a png";
  r = RunCommand(Yubi() + " detect --images " + (dir_ / "bad").string() + " --out " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("frame.png: cannot be read as an image"), std::string::npos) << r.output;
  std::ofstream(dir_ / "video.mp4") << "not a video";
  r = RunCommand(Yubi() + " detect --video " + (dir_ / "video.mp4").string() + " --out " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  r = RunCommand(Yubi() + " detect --images " + (dir_ / "bad").string() +
                 " --threshold 300 --out " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--threshold"), std::string::npos) << r.output;
}

TEST_F(DetectCli, MaskLearnedFromAnEmptyVolumeHidesItsReflections) {
  // An empty volume with static reflections: the mask learned from it ignores them, so a detect
  // through the mask finds nothing there.
  const std::string cfg = (dir_ / "empty.yaml").string();
  std::ofstream(cfg) << "format: yubi.config/1\nrig: " << Configs() << "/demo_rig.yaml\nfps: 120\n"
                     << "cameras: [{name: cam0}, {name: cam1}]\n"
                     << "synthetic: {motion: static, stray_reflections: {static_per_camera: 3}}\n";
  const std::string rec = (dir_ / "rec").string();
  auto r = RunCommand(Yubi() + " synth --config " + cfg +
                      " --motion static --seconds 0.05 --video raw --out " + rec);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Yubi() + " calibrate mask --recording " + rec + " --out " +
                 (dir_ / "masks").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("{name: cam0, mask: "), std::string::npos) << r.output;
  ASSERT_TRUE(fs::exists(dir_ / "masks" / "cam1.png"));
  // Everything that stood still (the reflections, and the still hand) is in the mask: the same
  // frames detected through it give nothing, without it everything.
  const std::string masked = (dir_ / "masked.yaml").string();
  std::ofstream(masked) << "format: yubi.config/1\nrig: " << Configs()
                        << "/demo_rig.yaml\nfps: 120\n"
                        << "cameras: [{name: cam0, mask: " << (dir_ / "masks" / "cam0.png").string()
                        << "}]\n";
  const std::string out = (dir_ / "o.csv").string();
  r = RunCommand(Yubi() + " detect --video " + rec + "/cam0.avi --config " + masked +
                 " --camera cam0 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(RowsPerImage(out).empty()) << r.output;
  r = RunCommand(Yubi() + " detect --video " + rec + "/cam0.avi --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_GE(RowsPerImage(out).size(), 5u) << r.output;
}

}  // namespace
}  // namespace yubi
