// Damaged recordings as a disk, a copy or a crash leaves them: a video with bytes overwritten in
// its middle, a video cut short (fewer frames than frames.csv says), an interrupted blobs.csv line
// and a cut frames.csv row. yubi track, serve --source and calibrate refuse each with the file and
// frame named, and read what is readable with --allow-incomplete, saying what they skipped.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "calibration/rig.h"
#include "capture/recording.h"
#include "tests/serve_util.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::TestConfig;
using testing::Yubi;

class CorruptRecording : public testing::TempDirTest {
 protected:
  std::string Track(const std::string& rec, const std::string& extra, int* code) {
    const auto r = RunCommand(Yubi() + " track " + extra + " --recording " + rec + " --out " +
                              (dir_ / "m.csv").string());
    *code = r.exit_code;
    return r.output;
  }
  std::string Serve(const std::string& rec, const std::string& extra, int* code) {
    const auto r =
        RunCommand(Yubi() + " serve --quiet --http off --fast " + extra +
                   " --pub tcp://127.0.0.1:17891 --ctl tcp://127.0.0.1:17892 --source " + rec);
    *code = r.exit_code;
    return r.output;
  }
};

std::string Contents(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST_F(CorruptRecording, BytesOverwrittenInAVideoNameTheFrameAndTheRestIsTracked) {
  const std::string cfg = TestConfig(dir_, "", "config.yaml", 30);
  const std::string rec = (dir_ / "rec").string();
  ASSERT_EQ(RunCommand(Yubi() + " synth --config " + cfg + " --seconds 0.5 --out " + rec).exit_code,
            0);
  const fs::path video = fs::path(rec) / "cam2.mkv";
  {
    std::fstream f(video, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(video) / 2));
    f.write("\xde\xad\xbe\xef\xde\xad\xbe\xef\xde\xad\xbe\xef", 12);
  }
  int code = 0;
  std::string out = Track(rec, "", &code);
  EXPECT_EQ(code, 2) << out;
  const std::regex refused(
      video.string() + ": frame [0-9]+ of the video is damaged.*: the image of " +
      "frame ([0-9]+) of camera 'cam2'; read the rest with --allow-incomplete");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, refused)) << out;
  const std::string frame = m[1];
  out = Track(rec, "--allow-incomplete", &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("skipped: " + video.string()), std::string::npos) << out;
  EXPECT_NE(out.find("the image of frame " + frame + " of camera 'cam2' is left out"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("wrote " + (dir_ / "m.csv").string() + ": 15 frames"), std::string::npos)
      << out;
  // The service replays it, saying what it left out; without the option it names the frame.
  out = Serve(rec, "--allow-incomplete", &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("the image of frame " + frame + " of camera 'cam2' is left out"),
            std::string::npos)
      << out;
  out = Serve(rec, "", &code);
  EXPECT_EQ(code, 2) << out;  // the replay was cut short: it fails, saying how to read the rest
  EXPECT_NE(out.find("cam2: replay ends: " + video.string() + ": frame "), std::string::npos)
      << out;
  EXPECT_NE(out.find("cam2: replay ended early: "), std::string::npos) << out;
  EXPECT_NE(out.find("(replay the rest with --allow-incomplete)"), std::string::npos) << out;
  EXPECT_NE(out.find("the image of frame " + frame + " of camera 'cam2'"), std::string::npos)
      << out;
}

TEST_F(CorruptRecording, AVideoCutShortIsNamedAndTheRecordingTracksFromItsObservations) {
  const std::string cfg = TestConfig(dir_, "", "config.yaml", 30);
  const std::string rec = (dir_ / "rec").string();
  ASSERT_EQ(
      RunCommand(Yubi() + " record --config " + cfg + " --seconds 1.5 --video-every 1 --out " + rec)
          .exit_code,
      0);
  const fs::path video = fs::path(rec) / "cam1.mkv";
  fs::resize_file(video, fs::file_size(video) / 2);
  int code = 0;
  std::string out = Track(rec, "", &code);
  EXPECT_EQ(code, 2) << out;
  EXPECT_TRUE(std::regex_search(
      out, std::regex(video.string() + ": video of camera 'cam1' has [0-9]+ frames but "
                                       "frames.csv lists [0-9]+ frames with video: its "
                                       "images end before frame [0-9]+; read the rest "
                                       "with --allow-incomplete")))
      << out;
  // Read as it is, the video's missing images are said; every frame set tracks from blobs.csv.
  out = Track(rec, "--allow-incomplete", &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_TRUE(std::regex_search(
      out, std::regex("skipped: " + video.string() +
                      ": video of camera 'cam1' ends after [0-9]+ "
                      "of [0-9]+ frames: frame [0-9]+ and the later ones keep their observations")))
      << out;
  RecordingReader::Options unchecked;
  unchecked.check_videos = false;
  const int64_t frames = RecordingReader::Open(rec, unchecked).frame_count();
  EXPECT_GE(frames, 20);
  EXPECT_NE(
      out.find("wrote " + (dir_ / "m.csv").string() + ": " + std::to_string(frames) + " frames"),
      std::string::npos)
      << out;
  out = Serve(rec, "--allow-incomplete", &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("ends after"), std::string::npos) << out;
  out = Serve(rec, "", &code);
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("its images end before frame"), std::string::npos) << out;
}

TEST_F(CorruptRecording, AnInterruptedBlobsLineAndACutFramesRowAreNamedAndCalibrationReadsTheRest) {
  const std::string cfg = TestConfig(dir_, "synthetic: {motion: lframe}\n", "config.yaml", 30);
  const std::string rec = (dir_ / "rec").string();
  ASSERT_EQ(
      RunCommand(Yubi() + " record --video none --config " + cfg + " --seconds 1.5 --out " + rec)
          .exit_code,
      0);
  const std::string rig = (dir_ / "rig.yaml").string();
  const std::string ground = " calibrate ground --frames 20 --rig " + rig + " --recording " + rec;
  auto r = RunCommand(Yubi() + ground + " --out " + (dir_ / "clean.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;

  // Line 5 of blobs.csv loses its tail, as a writer killed mid-line leaves it.
  std::string blobs = Contents(fs::path(rec) / "blobs.csv");
  size_t at = 0;
  for (int i = 0; i < 4; ++i) at = blobs.find('\n', at) + 1;
  const std::string line5 = blobs.substr(at, blobs.find('\n', at) - at);
  const std::string frame5 = line5.substr(0, line5.find(','));
  size_t fifth_comma = 0;
  for (int i = 0; i < 5; ++i) fifth_comma = line5.find(',', fifth_comma) + 1;
  blobs.erase(at + fifth_comma - 1, line5.size() - (fifth_comma - 1));
  std::ofstream(fs::path(rec) / "blobs.csv", std::ios::trunc) << blobs;
  r = RunCommand(Yubi() + ground + " --out " + (dir_ / "damaged.yaml").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(rec + "/blobs.csv:5: expected 7 fields, got 5 (frame " + frame5 +
                          "); read the rest with --allow-incomplete"),
            std::string::npos)
      << r.output;
  r = RunCommand(Yubi() + ground + " --allow-incomplete --out " + (dir_ / "damaged.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("skipped: " + rec + "/blobs.csv:5: expected 7 fields, got 5 (frame " +
                          frame5 + "): observation left out"),
            std::string::npos)
      << r.output;
  // One observation less: the same world within a tenth of a millimetre.
  const Rig clean = Rig::Load((dir_ / "clean.yaml").string());
  const Rig damaged = Rig::Load((dir_ / "damaged.yaml").string());
  ASSERT_EQ(clean.cameras.size(), damaged.cameras.size());
  for (size_t c = 0; c < clean.cameras.size(); ++c)
    EXPECT_LT((clean.cameras[c].Center() - damaged.cameras[c].Center()).norm(), 0.1)
        << clean.cameras[c].name;

  // frames.csv cut in its last row, as a copy that stopped leaves it.
  std::string frames = Contents(fs::path(rec) / "frames.csv");
  frames.resize(frames.size() - 5);
  const int cut_line = static_cast<int>(std::count(frames.begin(), frames.end(), '\n')) + 1;
  std::ofstream(fs::path(rec) / "frames.csv", std::ios::trunc) << frames;
  int code = 0;
  std::string out = Track(rec, "--from-blobs", &code);
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find(rec + "/frames.csv:" + std::to_string(cut_line) +
                     ": the last line is cut short (no line end)"),
            std::string::npos)
      << out;
  out = Track(rec, "--from-blobs --allow-incomplete", &code);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("skipped: " + rec + "/frames.csv:" + std::to_string(cut_line) +
                     ": the last line is cut short (no line end): left out"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("blobs.csv:5: expected 7 fields"), std::string::npos) << out;
}

}  // namespace
}  // namespace yubi
