// `yubi synth` as a user runs it: good runs write a complete recording, bad input gives a clear
// error and a non-zero exit, and never a recording that claims to be complete.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "capture/recording.h"
#include "tests/cli_util.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::Configs;
using testing::RunCommand;
using testing::Yubi;

class SynthCli : public testing::TempDirTest {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
};

TEST_F(SynthCli, WritesACompleteRecording) {
  const std::string out = (dir_ / "rec").string();
  const auto r = RunCommand(Yubi() + " synth --config " + Configs() +
                            "/demo.yaml --motion grasp --seconds 0.05 --no-video --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("wrote"), std::string::npos);
  const RecordingReader rec = RecordingReader::Open(out);
  EXPECT_TRUE(rec.info().complete);
  EXPECT_EQ(rec.frame_count(), 6);
  EXPECT_EQ(rec.info().source.at("motion"), "grasp");
  EXPECT_EQ(rec.ReadTruth()[0].size(), 10u);  // nine markers and the demo's moving stray
}

TEST_F(SynthCli, UnknownMotion) {
  const auto r = RunCommand(Yubi() + " synth --config " + Configs() +
                            "/demo.yaml --motion dance --seconds 1 --out " + (dir_ / "o").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("dance"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "o" / "session.yaml"));
}

TEST_F(SynthCli, MalformedRigNamesFileLineAndKey) {
  std::ifstream in(Configs() + "/demo_rig.yaml");
  std::string rig((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  rig.replace(rig.find("height: 1024"), 12, "height: tall");
  const std::string rig_path = Write("rig.yaml", rig);
  const std::string cfg = Write("cfg.yaml", "rig: rig.yaml\n");
  const auto r =
      RunCommand(Yubi() + " synth --config " + cfg + " --seconds 1 --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(
      r.output.find(rig_path + ":7:13: cameras[0].height: expected a whole number, got 'tall'"),
      std::string::npos)
      << r.output;
}

TEST_F(SynthCli, UnreadableConfig) {
  const std::string cfg = Write("cfg.yaml", "rig: [demo_rig.yaml\n");
  auto r =
      RunCommand(Yubi() + " synth --config " + cfg + " --seconds 1 --out " + (dir_ / "o").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("cfg.yaml:2:1: not valid YAML"), std::string::npos) << r.output;
  r = RunCommand(Yubi() + " synth --config " + (dir_ / "none.yaml").string() +
                 " --seconds 1 --out " + (dir_ / "o").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("none.yaml"), std::string::npos) << r.output;
}

TEST_F(SynthCli, UnwritableOrNonEmptyOutput) {
  auto r = RunCommand(Yubi() + " synth --config " + Configs() +
                      "/demo.yaml --seconds 0.1 --no-video --out /proc/yubi-out");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("/proc/yubi-out: cannot create the folder"), std::string::npos)
      << r.output;
  Write("keep.txt", "recorded data");
  r = RunCommand(Yubi() + " synth --config " + Configs() + "/demo.yaml --seconds 0.1 --out " +
                 dir_.string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("not empty"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir_ / "keep.txt"));
  EXPECT_FALSE(fs::exists(dir_ / "session.yaml"));
}

TEST_F(SynthCli, BadArguments) {
  auto r = RunCommand(Yubi() + " synth --config " + Configs() + "/demo.yaml --seconds -3 --out x");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--seconds"), std::string::npos) << r.output;
  r = RunCommand(Yubi() + " frobnicate");
  EXPECT_NE(r.exit_code, 0);
  r = RunCommand(Yubi() + " synth --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.output.find("--motion"), std::string::npos);
}

}  // namespace
}  // namespace yubi

namespace yubi {
namespace {

// A small recorded session kept in tests/data (60 frames, six half-size cameras, noise-free so it
// stays small), replayed through yubi track and scored against its ground truth.
TEST(ReplayData, KeptRecordingTracksToItsGroundTruth) {
  const std::string rec = std::string(YUBI_SOURCE_DIR) + "/tests/data/replay_grasp";
  const std::string out = (std::filesystem::temp_directory_path() /
                           ("yubi_replay_" + std::to_string(getpid()) + ".csv"))
                              .string();
  auto r = testing::RunCommand(testing::Yubi() + " track --recording " + rec + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = testing::RunCommand(testing::Yubi() + " eval --json --recording " + rec + " --markers " +
                          out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"frames\": 60"), std::string::npos) << r.output;
  const auto num = [&](const std::string& key) {
    const size_t at = r.output.find("\"" + key + "\": ");
    return at == std::string::npos ? -1.0 : std::stod(r.output.substr(at + key.size() + 4));
  };
  EXPECT_GE(num("rms"), 0.0);
  EXPECT_LT(num("rms"), 0.1);
  EXPECT_EQ(num("missed"), 0.0);
  EXPECT_EQ(num("frames_with_ghost"), 0.0);
  std::filesystem::remove(out);
}

}  // namespace
}  // namespace yubi
