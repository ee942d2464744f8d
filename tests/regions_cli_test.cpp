// Marker regions: a live recording's regions, detected again, give its live observations bit for
// bit — read directly, through yubi track and through yubi serve --source.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <thread>

#include "capture/recording.h"
#include "capture/regions.h"
#include "server/config.h"
#include "tests/serve_util.h"
#include "tracking/blob_detector.h"
#include "util/testing/busy_cores.h"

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
  const auto s = RunCommand(Yubi() + " serve --http off --config " + config_ + " --source " + dir +
                            " --from-regions --quiet --pub tcp://127.0.0.1:17795 --ctl "
                            "tcp://127.0.0.1:17796 --record " +
                            again);
  ASSERT_EQ(s.exit_code, 0) << s.output;
  EXPECT_EQ(Slurp(again + "/blobs.csv"), Slurp(dir + "/blobs.csv"));
  const RecordingReader rec = RecordingReader::Open(again);
  EXPECT_TRUE(rec.has_regions());
}

// blobs.csv's rows: [camera name][frame] → the observations' fields as written.
struct BlobRow {
  double x, y, area;
  int flags;
};
using BlobRows = std::map<std::string, std::map<int64_t, std::vector<BlobRow>>>;

BlobRows RecordedBlobs(const RecordingReader& rec) {
  BlobRows out;
  const auto blobs = rec.ReadBlobs();
  for (const FrameRow& row : rec.rows()) {
    if (!row.ok) continue;
    auto& v = out[rec.info().cameras[row.camera].name][row.frame];
    if (static_cast<size_t>(row.frame) < blobs.size())
      for (const Observation& o : blobs[row.frame][row.camera])
        v.push_back({o.x, o.y, o.area, int(o.flags)});
  }
  return out;
}

// yubi detect's rows (image = camera:frame).
BlobRows DetectedBlobs(const std::string& csv) {
  BlobRows out;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string image, f;
    std::vector<std::string> fields;
    while (std::getline(ss, f, ',')) fields.push_back(f);
    const size_t colon = fields.at(0).rfind(':');
    out[fields[0].substr(0, colon)][std::stoll(fields[0].substr(colon + 1))].push_back(
        {std::stod(fields[1]), std::stod(fields[2]), std::stod(fields[3]), std::stoi(fields[6])});
  }
  return out;
}

TEST_F(RegionsCli, DetectOnARecordingsRegionsFindsTheLiveObservations) {
  const std::string dir = Record("rec");
  const RecordingReader rec = RecordingReader::Open(dir);
  const BlobRows want = RecordedBlobs(rec);
  const std::string out = (dir_ / "detect.csv").string();
  const auto r = RunCommand(Yubi() + " detect --recording " + dir + " --from-regions --config " +
                            config_ + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("marker regions"), std::string::npos) << r.output;
  BlobRows got = DetectedBlobs(out);
  int64_t frames = 0, blobs = 0;
  for (const auto& [camera, by_frame] : want) {
    for (const auto& [frame, rows] : by_frame) {
      // A frame without blobs has no row in detect's output.
      const auto& g = got[camera][frame];
      ASSERT_EQ(g.size(), rows.size()) << camera << " frame " << frame;
      for (size_t i = 0; i < rows.size(); ++i) {
        EXPECT_NEAR(g[i].x, rows[i].x, 5.1e-5) << camera << " frame " << frame;  // %.4f
        EXPECT_NEAR(g[i].y, rows[i].y, 5.1e-5);
        EXPECT_NEAR(g[i].area, rows[i].area, 0.5);  // whole pixels (a split blob's halves)
        EXPECT_EQ(g[i].flags, rows[i].flags);
      }
      blobs += static_cast<int64_t>(rows.size());
      ++frames;
    }
  }
  EXPECT_GE(frames, 60);
  EXPECT_GT(blobs, frames * 5);
  // Only the recorded frames: nothing more.
  int64_t got_frames = 0;
  for (const auto& [camera, by_frame] : got)
    for (const auto& [frame, rows] : by_frame) got_frames += !rows.empty();
  EXPECT_LE(got_frames, frames);

  // A regions file cut by a crash inside its last zstd frame: refused with the file named, or read
  // up to it with --allow-incomplete.
  const std::string cut = (dir_ / "cut").string();
  fs::copy(dir, cut, fs::copy_options::recursive);
  const fs::path regions = fs::path(cut) / "cam0.regions";
  ASSERT_TRUE(fs::exists(regions));
  fs::resize_file(regions, fs::file_size(regions) - 50);
  const auto refused = RunCommand(Yubi() + " detect --recording " + cut +
                                  " --from-regions --config " + config_ + " --out " + out);
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_NE(refused.output.find("cam0.regions"), std::string::npos) << refused.output;
  const auto anyway = RunCommand(Yubi() + " detect --recording " + cut +
                                 " --from-regions --allow-incomplete --camera cam0 --config " +
                                 config_ + " --out " + out);
  ASSERT_EQ(anyway.exit_code, 0) << anyway.output;
  got = DetectedBlobs(out);
  EXPECT_EQ(got.size(), 1u);  // --camera: that camera only
  ASSERT_FALSE(got["cam0"].empty());
  EXPECT_LT(got["cam0"].rbegin()->first, want.at("cam0").rbegin()->first);
  for (const auto& [frame, rows] : got["cam0"])
    EXPECT_EQ(rows.size(), want.at("cam0").at(frame).size()) << "frame " << frame;
}

TEST_F(RegionsCli, FastReplayBehindALoadedMachineReplaysEveryRecordedSet) {
  const std::string dir = Record("rec");
  const RecordingReader rec = RecordingReader::Open(dir);
  int64_t recorded_ok = 0;
  for (const FrameRow& row : rec.rows()) recorded_ok += row.ok;
  // Every core busy while the replay runs as fast as it can (its cameras then outrun the tracking
  // thread, or one camera's thread is starved): a replay waits, it does not drop.
  testing::BusyCores load;
  const std::string again = (dir_ / "again").string();
  const auto s = RunCommand(Yubi() + " serve --http off --config " + config_ + " --source " + dir +
                            " --from-regions --fast --quiet --pub tcp://127.0.0.1:17797 --ctl "
                            "tcp://127.0.0.1:17798 --record " +
                            again);
  load.Stop();
  ASSERT_EQ(s.exit_code, 0) << s.output;
  const RecordingReader replayed = RecordingReader::Open(again);
  EXPECT_EQ(replayed.frame_count(), rec.frame_count());
  int64_t replayed_ok = 0;
  for (const FrameRow& row : replayed.rows()) replayed_ok += row.ok;
  EXPECT_EQ(replayed_ok, recorded_ok);
  EXPECT_EQ(Slurp(again + "/blobs.csv"), Slurp(dir + "/blobs.csv"));
}

}  // namespace
}  // namespace yubi
