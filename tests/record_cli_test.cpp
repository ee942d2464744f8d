// yubi record from configured cameras, and a session where one camera cannot be opened.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/types.h>

#include <array>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "capture/recording.h"
#include "capture/video.h"
#include "tests/serve_util.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::TestConfig;
using testing::Yubi;

class RecordCli : public testing::TempDirTest {};

TEST_F(RecordCli, RecordsSyntheticCamerasWithVideoAndObservations) {
  const std::string cfg = TestConfig(dir_, "", "config.yaml", 30);
  // Every 3rd frame asked for: on a machine whose cores are busy (tests side by side) the
  // encoders' own timing, at background priority, may find no time at all.
  const auto r = RunCommand(Yubi() + " record --config " + cfg +
                            " --seconds 4 --video-every 3 --out " + (dir_ / "rec").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const RecordingReader rec = RecordingReader::Open((dir_ / "rec").string());
  EXPECT_TRUE(rec.info().complete);
  EXPECT_GE(rec.frame_count(), 50);  // 4 s at 30 Hz, less start-up, on a loaded machine
  EXPECT_TRUE(rec.has_video());
  EXPECT_TRUE(rec.has_blobs());
  // Every frame has its 2-D row; every image the video keeps is there and decodes.
  int ok = 0, video = 0;
  for (const FrameRow& row : rec.rows())
    if (row.camera == 0) {
      ok += row.ok;
      video += row.video;
    }
  EXPECT_GE(ok, 50);
  EXPECT_GE(video, 1);
  EXPECT_GE(rec.info().video_every, 1);
  auto stream = rec.OpenCamera(0);
  FrameRow row;
  std::vector<uint8_t> img;
  int decoded = 0;
  while (stream.Next(&row, &img)) decoded += row.ok;
  EXPECT_EQ(decoded, video);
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
  const auto r = RunCommand(Yubi() + " record --video none --config " + cfg +
                            " --seconds 1 --out " + (dir_ / "rec").string());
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
                       (dir_ / "rec").string())
                .exit_code,
            0);
  fs::remove(dir_ / "rec" / "cam3.mkv");
  auto r = RunCommand(Yubi() + " serve --quiet --http off --config " + cfg + " --source " +
                      (dir_ / "rec").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("cam3.mkv: video of camera 'cam3' is missing"), std::string::npos)
      << r.output;
  r = RunCommand(Yubi() + " track --recording " + (dir_ / "rec").string() + " --out " +
                 (dir_ / "m.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("cam3"), std::string::npos) << r.output;
  // A rig without the recording's cameras.
  ASSERT_EQ(RunCommand(Yubi() + " synth --config " + cfg + " --seconds 0.2 --out " +
                       (dir_ / "rec2").string())
                .exit_code,
            0);
  r = RunCommand(Yubi() + " track --recording " + (dir_ / "rec2").string() + " --rig " +
                 testing::Configs() + "/demo_rig.yaml --out " + (dir_ / "m2.csv").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("in the rig but"), std::string::npos) << r.output;
}

// Rows of frames.csv per camera: ok, dropped, with video; and the last frame.
struct Counts {
  std::map<std::string, std::array<int64_t, 3>> cameras;
  int64_t last_frame = -1;
};
Counts CountRows(const fs::path& csv) {
  Counts c;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    if (f.size() != 5) continue;
    auto& n = c.cameras[f[1]];
    ++n[f[3] == "ok" ? 0 : 1];
    n[2] += f[4] == "1";
    c.last_frame = std::max<int64_t>(c.last_frame, std::stoll(f[0]));
  }
  return c;
}

TEST_F(RecordCli, TheSummaryMatchesTheFilesAndTheDecimationIsInSessionYaml) {
  const std::string cfg = TestConfig(dir_, "", "config.yaml", 30);
  const fs::path rec = dir_ / "rec";
  const auto r = RunCommand(Yubi() + " record --config " + cfg +
                            " --seconds 1.5 --video-every 3 --out " + rec.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const RecordingReader reader = RecordingReader::Open(rec.string());
  EXPECT_EQ(reader.info().video_every, 3);
  const Counts counts = CountRows(rec / "frames.csv");
  ASSERT_EQ(counts.cameras.size(), 6u);
  int64_t sets = 0;
  {
    const std::smatch m = [&] {
      std::smatch mm;
      std::regex_search(r.output, mm, std::regex("(\\d+) frame sets"));
      return mm;
    }();
    ASSERT_FALSE(m.empty()) << r.output;
    sets = std::stoll(m[1]);
  }
  EXPECT_EQ(sets, reader.frame_count());
  EXPECT_GE(sets, 20);
  for (size_t i = 0; i < 6; ++i) {
    const std::string name = reader.info().cameras[i].name;
    const auto& n = counts.cameras.at(name);
    // Every ok frame has its marker regions.
    const std::string expect = name + " " + std::to_string(n[0]) + " ok, " + std::to_string(n[1]) +
                               " dropped, " + std::to_string(n[0]) + " with regions, " +
                               std::to_string(n[2]) + " in video";
    EXPECT_NE(r.output.find(expect), std::string::npos) << expect << "\n" << r.output;
    EXPECT_EQ(CountVideoFrames((rec / reader.info().cameras[i].video).string()), n[2]) << name;
    // Every third frame, never more; those the encoder could not take are counted as skipped.
    std::smatch m;
    ASSERT_TRUE(std::regex_search(r.output, m, std::regex(expect + ", (\\d+) skipped")));
    const int64_t skipped = std::stoll(m[1]);
    EXPECT_LE(n[2], (n[0] + 2) / 3 + 1) << name;
    EXPECT_GE(n[2] + skipped, n[0] / 3 - 3) << name;
  }
}

TEST_F(RecordCli, AKilledRecordingLosesAtMostTheLastSecondAndReadsWithTheOption) {
  const double fps = 30;
  const std::string cfg = TestConfig(dir_, "", "config.yaml", fps);
  const fs::path rec = dir_ / "rec";
  const std::string pid_file = (dir_ / "pid").string();
  ASSERT_EQ(
      std::system((Yubi() + " record --config " + cfg + " --seconds 60 --out " + rec.string() +
                   " > " + (dir_ / "log").string() + " 2>&1 & echo $! > " + pid_file)
                      .c_str()),
      0);
  pid_t pid = 0;
  std::ifstream(pid_file) >> pid;
  ASSERT_GT(pid, 0);
  // From the first rows on disk, record 2.5 s more, then kill.
  using Clock = std::chrono::steady_clock;
  const auto give_up = Clock::now() + std::chrono::seconds(20);
  while (CountRows(rec / "frames.csv").last_frame < 0 && Clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const int64_t first = CountRows(rec / "frames.csv").last_frame;
  if (first < 0) kill(pid, SIGKILL);
  ASSERT_GE(first, 0) << "no rows within 20 s: "
                      << std::string(
                             std::istreambuf_iterator<char>(std::ifstream(dir_ / "log").rdbuf()),
                             {});
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // Frames up to a second before the kill are on disk (a loaded machine gets a little slack).
  const Counts counts = CountRows(rec / "frames.csv");
  EXPECT_GE(counts.last_frame, first + static_cast<int64_t>(1.2 * fps)) << counts.last_frame;
  for (const auto& [name, n] : counts.cameras) EXPECT_GT(n[0], 0) << name;

  auto t = RunCommand(Yubi() + " track --recording " + rec.string() + " --out " +
                      (dir_ / "m.csv").string());
  EXPECT_EQ(t.exit_code, 2) << t.output;
  EXPECT_NE(t.output.find("--allow-incomplete"), std::string::npos) << t.output;
  t = RunCommand(Yubi() + " track --allow-incomplete --recording " + rec.string() + " --out " +
                 (dir_ / "m.csv").string());
  ASSERT_EQ(t.exit_code, 0) << t.output;
  EXPECT_NE(t.output.find("wrote " + (dir_ / "m.csv").string() + ": " +
                          std::to_string(counts.last_frame + 1) + " frames"),
            std::string::npos)
      << t.output;
  // The service replays it too, from its observations.
  const auto s =
      RunCommand(Yubi() + " serve --quiet --http off --fast --allow-incomplete --pub " +
                 "tcp://127.0.0.1:17791 --ctl tcp://127.0.0.1:17792 --source " + rec.string());
  EXPECT_EQ(s.exit_code, 0) << s.output;
}

}  // namespace
}  // namespace yubi
