// yubi record from configured cameras, and a session where one camera cannot be opened.
#include <gtest/gtest.h>

#include <filesystem>

#include "capture/recording.h"
#include "tests/serve_util.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::TestConfig;
using testing::Yubi;

class RecordCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("yubi_record_" + std::to_string(getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(RecordCli, RecordsSyntheticCamerasWithVideoAndObservations) {
  const std::string cfg = TestConfig(dir_, "", "config.yaml", 30);
  const auto r = RunCommand(Yubi() + " record --config " + cfg + " --seconds 2 --out " +
                            (dir_ / "rec").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const RecordingReader rec = RecordingReader::Open((dir_ / "rec").string());
  EXPECT_TRUE(rec.info().complete);
  EXPECT_GE(rec.frame_count(), 25);  // 2 s at 30 Hz, less start-up, on a loaded machine
  EXPECT_TRUE(rec.has_video());
  EXPECT_TRUE(rec.has_blobs());
  // Every recorded image is there and decodes.
  auto stream = rec.OpenCamera(0);
  FrameRow row;
  std::vector<uint8_t> img;
  int ok = 0;
  while (stream.Next(&row, &img)) ok += row.ok;
  EXPECT_GE(ok, 25);
  // And tracks.
  const auto t = RunCommand(Yubi() + " track --recording " + (dir_ / "rec").string() + " --out " +
                            (dir_ / "m.csv").string());
  EXPECT_EQ(t.exit_code, 0) << t.output;
}

TEST_F(RecordCli, ACameraThatCannotBeOpenedIsReportedAndTheOthersRecord) {
  const std::string cfg = TestConfig(dir_,
                                     "cameras:\n  - {name: cam0}\n  - {name: cam1}\n"
                                     "  - {name: cam2, backend: v4l2, device: /dev/video-none}\n"
                                     "  - {name: cam3}\n  - {name: cam4}\n  - {name: cam5}\n",
                                     "config.yaml", 30);
  const auto r = RunCommand(Yubi() + " record --video none --config " + cfg + " --seconds 1 --out " +
                            (dir_ / "rec").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("camera failed: cam2"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("/dev/video-none"), std::string::npos) << r.output;
  const RecordingReader rec = RecordingReader::Open((dir_ / "rec").string());
  int cam2_ok = 0, others_ok = 0;
  for (const FrameRow& row : rec.rows()) (row.camera == 2 ? cam2_ok : others_ok) += row.ok;
  EXPECT_EQ(cam2_ok, 0);
  EXPECT_GT(others_ok, 5 * 20);
}

TEST_F(RecordCli, BadPlaybackInputNamesTheCameraAndFile) {
  const std::string cfg = TestConfig(dir_, "", "config.yaml", 30);
  ASSERT_EQ(RunCommand(Yubi() + " synth --config " + cfg + " --seconds 0.2 --out " +
                       (dir_ / "rec").string()).exit_code, 0);
  fs::remove(dir_ / "rec" / "cam3.mkv");
  auto r = RunCommand(Yubi() + " serve --quiet --config " + cfg + " --source " + (dir_ / "rec").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("cam3.mkv: video of camera 'cam3' is missing"), std::string::npos) << r.output;
  r = RunCommand(Yubi() + " track --recording " + (dir_ / "rec").string() + " --out " +
                 (dir_ / "m.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("cam3"), std::string::npos) << r.output;
  // A rig without the recording's cameras.
  ASSERT_EQ(RunCommand(Yubi() + " synth --config " + cfg + " --seconds 0.2 --out " +
                       (dir_ / "rec2").string()).exit_code, 0);
  r = RunCommand(Yubi() + " track --recording " + (dir_ / "rec2").string() + " --rig " +
                 testing::Configs() + "/demo_rig.yaml --out " + (dir_ / "m2.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("in the rig but"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace yubi
