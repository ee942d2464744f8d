// The one reader of a recording's observations: cameras by name, dropped and missing rows absent,
// the set's time its earliest camera's, the videos and blobs.csv alike.
#include "tracking/recording_observations.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "util/error.h"

namespace yubi {
namespace {

namespace fs = std::filesystem;

PinholeCamera Camera(const std::string& name, int width, int height) {
  PinholeCamera c;
  c.name = name;
  c.width = width;
  c.height = height;
  c.fx = c.fy = 100;
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  return c;
}

RecordingCamera Recorded(const std::string& name, int width, int height) {
  RecordingCamera c;
  c.name = name;
  c.width = width;
  c.height = height;
  return c;
}

// One observation (as a list), or what the reader gave for an absent camera.
struct Seen {
  bool present = false;
  std::vector<Observation> obs;
};
using Sets = std::vector<std::pair<int64_t, std::vector<Seen>>>;  // (timestamp, [rig camera])

Sets ReadAll(const RecordingReader& rec, const Rig& rig, const RecordingObservationOptions& o,
             ObservationSource* used = nullptr) {
  Sets out;
  const ObservationSource src = ForEachRecordingFrameSet(
      rec, rig, o,
      [&](int64_t f, int64_t ts, const std::vector<const std::vector<Observation>*>& obs) {
        EXPECT_EQ(f, static_cast<int64_t>(out.size()));
        std::vector<Seen> s(obs.size());
        for (size_t c = 0; c < obs.size(); ++c)
          if (obs[c]) s[c] = {true, *obs[c]};
        out.emplace_back(ts, std::move(s));
      });
  if (used) *used = src;
  return out;
}

class RecordingObservations : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("yubi_recobs_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// A recording written by hand (docs/formats.md) from another system's detections: cameras a, b, c;
// b drops frame 1; c has no row for frame 2 (cut by a crash) and no blob in frame 0; a's and c's
// clocks run ahead of b's.
TEST_F(RecordingObservations, CamerasByNameDroppedAndMissingRowsAbsentSetTimeEarliest) {
  fs::create_directories(dir_);
  SessionInfo info;
  info.fps = 100;
  info.frames = 3;
  info.complete = true;
  for (const char* n : {"a", "b", "c"}) info.cameras.push_back(Recorded(n, 64, 48));
  std::ofstream(dir_ / "session.yaml") << SessionInfoToYaml(info);
  std::ofstream(dir_ / "frames.csv") << "frame,camera,timestamp_ns,status,video\n"
                                        "0,a,1003,ok,0\n0,b,1000,ok,0\n0,c,1005,ok,0\n"
                                        "1,a,2003,ok,0\n1,b,1990,dropped,0\n1,c,2005,ok,0\n"
                                        "2,a,3003,ok,0\n2,b,3000,ok,0\n";
  // A blob of b in its dropped frame 1 is not an observation: the row says the camera had none.
  std::ofstream(dir_ / "blobs.csv") << "frame,camera,x,y,area,peak,flags\n"
                                       "0,a,10,11,5,200,0\n0,b,20,21,5,200,0\n"
                                       "1,a,12,13,5,200,0\n1,b,99,99,5,200,0\n1,c,30,31,5,200,0\n"
                                       "2,a,14,15,5,200,0\n2,b,22,23,5,200,0\n2,c,88,88,5,200,0\n";
  const RecordingReader rec = RecordingReader::Open(dir_.string());
  EXPECT_EQ(ReplaySource(rec, false), ObservationSource::kBlobs);  // no video: the observations

  // The rig lists the cameras in another order than the recording: c, a, b.
  Rig rig;
  rig.cameras = {Camera("c", 64, 48), Camera("a", 64, 48), Camera("b", 64, 48)};
  RecordingObservationOptions o;
  o.source = ObservationSource::kBlobs;
  ObservationSource used;
  const Sets sets = ReadAll(rec, rig, o, &used);
  EXPECT_EQ(used, ObservationSource::kBlobs);
  ASSERT_EQ(sets.size(), 3u);
  // Frame 0: all ok; c saw nothing (present, empty).
  EXPECT_EQ(sets[0].first, 1000);
  ASSERT_TRUE(sets[0].second[0].present);
  EXPECT_TRUE(sets[0].second[0].obs.empty());
  ASSERT_EQ(sets[0].second[1].obs.size(), 1u);
  EXPECT_EQ(sets[0].second[1].obs[0].x, 10);  // a
  ASSERT_EQ(sets[0].second[2].obs.size(), 1u);
  EXPECT_EQ(sets[0].second[2].obs[0].x, 20);  // b
  // Frame 1: b dropped (absent, its stray row ignored); the set's time is a's, the earliest ok.
  EXPECT_EQ(sets[1].first, 2003);
  EXPECT_FALSE(sets[1].second[2].present);
  ASSERT_EQ(sets[1].second[0].obs.size(), 1u);
  EXPECT_EQ(sets[1].second[0].obs[0].x, 30);  // c
  EXPECT_EQ(sets[1].second[1].obs[0].x, 12);  // a
  // Frame 2: c has no row (absent).
  EXPECT_EQ(sets[2].first, 3000);
  EXPECT_FALSE(sets[2].second[0].present);
  EXPECT_EQ(sets[2].second[1].obs[0].x, 14);
  EXPECT_EQ(sets[2].second[2].obs[0].x, 22);

  // Every n-th set, at most k of them.
  o.frame_step = 2;
  const Sets stepped = [&] {
    Sets s;
    ForEachRecordingFrameSet(rec, rig, o, [&](int64_t f, int64_t ts, const auto&) {
      s.push_back({f, {}});
    });
    return s;
  }();
  ASSERT_EQ(stepped.size(), 2u);
  EXPECT_EQ(stepped[1].first, 2);
  o.frame_step = 1;

  // A rig camera the recording lacks, or of another size, is refused by name.
  Rig missing = rig;
  missing.cameras.push_back(Camera("d", 64, 48));
  try {
    ReadAll(rec, missing, o);
    FAIL() << "a rig camera the recording lacks was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no camera 'd'"), std::string::npos) << e.what();
  }
  Rig other_size = rig;
  other_size.cameras[1] = Camera("a", 640, 480);
  try {
    ReadAll(rec, other_size, o);
    FAIL() << "a rig camera of another size was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("camera 'a' is 64x48 in the recording but 640x480"),
              std::string::npos)
        << e.what();
  }
  // Asked for video it does not have: refused, naming the recording.
  o.source = ObservationSource::kVideo;
  EXPECT_THROW(ReadAll(rec, rig, o), InputError);

  // The rig of the recording's cameras, in the recording's order, from a rig file.
  const fs::path rig_path = dir_ / "rig.yaml";
  rig.Save(rig_path.string());
  const Rig ordered = RigForRecording(rec, rig_path.string());
  ASSERT_EQ(ordered.cameras.size(), 3u);
  EXPECT_EQ(ordered.cameras[0].name, "a");
  EXPECT_EQ(ordered.cameras[2].name, "c");
  // Without one, the recording's own, which this one lacks.
  try {
    RigForRecording(rec, "");
    FAIL() << "a recording without a rig gave one";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("session.yaml: the recording has no rig"),
              std::string::npos)
        << e.what();
  }
}

// The same frames from the video (detected again), from the marker regions (detected again) and
// from blobs.csv (detected live) give the same observations, camera for camera, dropped frames
// absent in all three.
TEST_F(RecordingObservations, VideoAndBlobsGiveTheSameObservations) {
  const int w = 48, h = 32;
  Rig rig;
  rig.cameras = {Camera("left", w, h), Camera("right", w, h)};
  SessionInfo info;
  info.fps = 100;
  info.rig = rig;
  for (const auto& c : rig.cameras) info.cameras.push_back(Recorded(c.name, w, h));
  RecordingWriterOptions wo;
  wo.codec = VideoCodec::kRaw;
  wo.regions = true;
  BlobDetector detector{BlobDetectorOptions{}};
  {
    RecordingWriter writer(dir_.string(), info, wo);
    std::vector<uint8_t> img(static_cast<size_t>(w) * h);
    std::vector<Observation> blobs;
    for (int f = 0; f < 4; ++f) {
      std::vector<RecordingWriter::CameraFrame> frames(2);
      std::vector<std::vector<Observation>> found(2);
      std::vector<RegionFrame> regions(2);
      std::vector<std::vector<uint8_t>> images(2, img);
      for (int c = 0; c < 2; ++c) {
        std::fill(images[c].begin(), images[c].end(), 10);
        // A 4×4 marker that moves with the frame, elsewhere on each camera.
        const int x0 = 8 + 5 * f + 14 * c, y0 = 6 + 3 * f + 4 * c;
        for (int y = y0; y < y0 + 4; ++y)
          for (int x = x0; x < x0 + 4; ++x) images[c][y * w + x] = 220;
        frames[c].timestamp_ns = 10000000LL * f + 7 * c;
        frames[c].dropped = f == 2 && c == 1;
        frames[c].image = frames[c].dropped ? nullptr : images[c].data();
        frames[c].stride = w;
        if (!frames[c].dropped) detector.Detect(images[c].data(), w, h, w, &found[c]);
        if (!frames[c].dropped)
          detector.ExtractRegions(images[c].data(), w, h, w, wo.region_margin, &regions[c]);
      }
      writer.WriteFrameSet(f, frames);
      for (int c = 0; c < 2; ++c) {
        if (frames[c].dropped) continue;
        writer.WriteBlobs(f, c, found[c]);
        writer.WriteRegions(f, c, regions[c]);
      }
    }
    writer.Finish();
  }
  const RecordingReader rec = RecordingReader::Open(dir_.string());
  EXPECT_EQ(ReplaySource(rec, false), ObservationSource::kVideo);
  EXPECT_EQ(ReplaySource(rec, true), ObservationSource::kBlobs);
  EXPECT_EQ(ReplaySource(rec, false, true), ObservationSource::kRegions);
  const Rig ordered = RigForRecording(rec, "");
  RecordingObservationOptions o;
  o.source = ObservationSource::kVideo;
  const Sets video = ReadAll(rec, ordered, o);
  o.source = ObservationSource::kBlobs;
  const Sets blobs = ReadAll(rec, ordered, o);
  o.source = ObservationSource::kRegions;
  const Sets regions = ReadAll(rec, ordered, o);
  ASSERT_EQ(video.size(), 4u);
  ASSERT_EQ(blobs.size(), 4u);
  ASSERT_EQ(regions.size(), 4u);
  for (size_t f = 0; f < 4; ++f) {
    EXPECT_EQ(video[f].first, 10000000LL * static_cast<int64_t>(f));
    EXPECT_EQ(blobs[f].first, video[f].first);
    for (int c = 0; c < 2; ++c) {
      const bool dropped = f == 2 && c == 1;
      EXPECT_EQ(video[f].second[c].present, !dropped) << "frame " << f << " camera " << c;
      EXPECT_EQ(blobs[f].second[c].present, !dropped) << "frame " << f << " camera " << c;
      EXPECT_EQ(regions[f].second[c].present, !dropped) << "frame " << f << " camera " << c;
      if (dropped) continue;
      ASSERT_EQ(video[f].second[c].obs.size(), 1u);
      ASSERT_EQ(blobs[f].second[c].obs.size(), 1u);
      // The marker's centre, to the precision blobs.csv keeps.
      EXPECT_NEAR(video[f].second[c].obs[0].x, 8 + 5 * f + 14 * c + 1.5, 0.01);
      EXPECT_NEAR(video[f].second[c].obs[0].y, 6 + 3 * f + 4 * c + 1.5, 0.01);
      EXPECT_NEAR(blobs[f].second[c].obs[0].x, video[f].second[c].obs[0].x, 1e-3);
      EXPECT_NEAR(blobs[f].second[c].obs[0].y, video[f].second[c].obs[0].y, 1e-3);
      // The regions hold what the detection needs: the same observation, bit for bit.
      ASSERT_EQ(regions[f].second[c].obs.size(), 1u);
      EXPECT_EQ(regions[f].second[c].obs[0].x, video[f].second[c].obs[0].x);
      EXPECT_EQ(regions[f].second[c].obs[0].y, video[f].second[c].obs[0].y);
      EXPECT_EQ(regions[f].second[c].obs[0].area, video[f].second[c].obs[0].area);
    }
  }
}

}  // namespace
}  // namespace yubi
