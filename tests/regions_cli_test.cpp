// Marker regions: a live recording's regions, detected again, give its live observations bit for
// bit — read directly, through yubi track and through yubi serve --source.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "capture/recording.h"
#include "capture/regions.h"
#include "server/config.h"
#include "tests/serve_util.h"
#include "tracking/blob_detector.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::TestConfig;
using testing::Yubi;

class RegionsCli : public testing::TempDirTest {
 protected:
  void SetUp() override {
    testing::TempDirTest::SetUp();
    // The automatic threshold (the background and noise measured on the whole image), on blobs
    // like a real camera's: saturated cores, halos, a sloped background; stray reflections.
    config_ = TestConfig(dir_,
                         "synthetic:\n  motion: free\n  seed: 3\n  render:\n"
                         "    real_blobs: {gain: 2.0}\n"
                         "  stray_reflections: {static_per_camera: 2, moving: 1}\n",
                         "config.yaml", 60);
    std::ifstream in(config_);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = std::regex_replace(ss.str(), std::regex("detection: \\{[^}]*\\}"),
                                                "detection: {min_area: 1}");
    std::ofstream(config_) << text;
  }

  std::string Record(const std::string& name) {
    const std::string out = (dir_ / name).string();
    const auto r = RunCommand(Yubi() + " record --config " + config_ +
                              " --seconds 2 --video none --out " + out);
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return out;
  }
  std::string config_;
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST_F(RegionsCli, RegionsDetectedAgainGiveTheLiveObservationsExactly) {
  const std::string dir = Record("rec");
  const RecordingReader rec = RecordingReader::Open(dir);
  ASSERT_TRUE(rec.has_regions());
  const auto live = rec.ReadBlobs();
  const Config config = Config::Load(config_);
  const SessionInfo& info = rec.info();
  int64_t frames = 0, blobs = 0, split = 0, saturated = 0;
  for (size_t c = 0; c < info.cameras.size(); ++c) {
    const auto& cam = info.cameras[c];
    RegionReader regions = rec.OpenRegions(static_cast<int>(c));
    EXPECT_EQ(regions.margin(), std::max(4, config.detection.margin));
    std::vector<uint8_t> image(static_cast<size_t>(cam.width) * cam.height, 0);
    BlobDetector detector(config.detection);
    std::vector<Observation> got;
    RegionFrame f;
    std::vector<int64_t> ok_frames;
    for (const FrameRow& row : rec.rows())
      if (row.camera == static_cast<int>(c) && row.ok) ok_frames.push_back(row.frame);
    size_t k = 0;
    while (regions.Next(&f)) {
      // Every ok frame has its regions, in order, and nothing else has.
      ASSERT_LT(k, ok_frames.size());
      ASSERT_EQ(f.frame, ok_frames[k++]);
      std::fill(image.begin(), image.end(), 0);
      ASSERT_TRUE(f.Paint(image.data(), cam.width, cam.height, cam.width));
      detector.DetectWithBackground(image.data(), cam.width, cam.height, cam.width, f.background,
                                    f.noise, &got);
      EXPECT_EQ(detector.stats().threshold, f.threshold);
      const auto& want = live[f.frame][c];
      ASSERT_EQ(got.size(), want.size()) << cam.name << " frame " << f.frame;
      for (size_t i = 0; i < got.size(); ++i) {
        // blobs.csv holds each float in its shortest exact form: equal means bit-identical.
        EXPECT_EQ(got[i].x, want[i].x) << cam.name << " frame " << f.frame << " blob " << i;
        EXPECT_EQ(got[i].y, want[i].y);
        EXPECT_EQ(got[i].area, want[i].area);
        EXPECT_EQ(got[i].peak, want[i].peak);
        EXPECT_EQ(got[i].flags, want[i].flags);
        split += (got[i].flags & Observation::kSplit) != 0;
        saturated += (got[i].flags & Observation::kSaturated) != 0;
      }
      blobs += static_cast<int64_t>(got.size());
      ++frames;
    }
    EXPECT_EQ(k, ok_frames.size()) << cam.name << ": frames without regions";
  }
  EXPECT_GE(frames, 60);         // 2 s of six cameras at 60 Hz, less what a loaded machine sheds
  EXPECT_GT(blobs, frames * 5);  // the hand's markers and the strays
  EXPECT_GT(saturated, 0);
  // The image alone does not give them: the background and noise of the whole image do.
  RegionReader r0 = rec.OpenRegions(0);
  RegionFrame f;
  ASSERT_TRUE(r0.Next(&f));
  EXPECT_GT(f.background, 4);
  EXPECT_GT(f.noise, 1);
  (void)split;
}

TEST_F(RegionsCli, TrackAndServeReplayTheRegionsAsTheLiveObservations) {
  const std::string dir = Record("rec");
  // yubi track from the regions labels exactly what it labels from the observations.
  const auto a = RunCommand(Yubi() + " track --recording " + dir + " --config " + config_ +
                            " --from-regions --out " + (dir_ / "regions.csv").string());
  ASSERT_EQ(a.exit_code, 0) << a.output;
  const auto b = RunCommand(Yubi() + " track --recording " + dir + " --config " + config_ +
                            " --from-blobs --out " + (dir_ / "blobs.csv").string());
  ASSERT_EQ(b.exit_code, 0) << b.output;
  const std::string markers = Slurp((dir_ / "regions.csv").string());
  EXPECT_GT(markers.size(), 1000u);
  EXPECT_EQ(markers, Slurp((dir_ / "blobs.csv").string()));
  // yubi serve --source from the regions (at the recording's pace), recorded again: the same
  // observations, and regions.
  const std::string again = (dir_ / "again").string();
  const auto s = RunCommand(Yubi() + " serve --config " + config_ + " --source " + dir +
                            " --from-regions --quiet --pub tcp://127.0.0.1:17795 --ctl "
                            "tcp://127.0.0.1:17796 --record " +
                            again);
  ASSERT_EQ(s.exit_code, 0) << s.output;
  EXPECT_EQ(Slurp(again + "/blobs.csv"), Slurp(dir + "/blobs.csv"));
  const RecordingReader rec = RecordingReader::Open(again);
  EXPECT_TRUE(rec.has_regions());
}

}  // namespace
}  // namespace yubi
