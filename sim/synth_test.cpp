#include "sim/synth.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace yubi {
namespace {

// The demo rig at a quarter of its resolution: the same geometry, small images for fast tests.
Rig SmallDemoRig() {
  return Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml").Scaled(0.25);
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

fs::path Temp(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("yubi_synth_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(p);
  return p;
}

SimOptions Options() {
  SimOptions o;
  o.motion.kind = MotionKind::kGrasp;
  o.motion.seed = 9;
  o.motion.moving_strays = 1;
  o.render.static_strays_per_camera = 1;
  o.render.drop_probability = 0.05;
  return o;
}

TEST(Synth, RecordingReadsBackFrameExactWithTruth) {
  const SyntheticWorld world(SmallDemoRig(), Options(), 120);
  const fs::path dir = Temp("exact");
  SynthOptions so;
  so.seconds = 0.5;
  const SynthSummary summary = WriteSyntheticRecording(world, dir.string(), so);
  EXPECT_EQ(summary.frames, 60);
  EXPECT_GT(summary.dropped, 0);

  const RecordingReader reader = RecordingReader::Open(dir.string());
  EXPECT_TRUE(reader.info().complete);
  EXPECT_EQ(reader.frame_count(), 60);
  ASSERT_TRUE(reader.info().rig.has_value());
  EXPECT_EQ(reader.info().rig->cameras.size(), 6u);
  EXPECT_EQ(reader.info().source.at("motion"), "grasp");
  const auto truth = reader.ReadTruth();
  ASSERT_EQ(truth.size(), 60u);
  for (int c = 0; c < 6; ++c) {
    auto stream = reader.OpenCamera(c);
    FrameRow row;
    std::vector<uint8_t> img, expected(static_cast<size_t>(320) * 256);
    while (stream.Next(&row, &img)) {
      const FrameTruth t = world.Truth(row.frame);
      EXPECT_EQ(row.ok, !t.dropped[c]);
      EXPECT_EQ(row.timestamp_ns, t.timestamp_ns);
      if (!row.ok) continue;
      world.Render(c, t, expected.data(), 320);
      ASSERT_EQ(img, expected) << "camera " << c << " frame " << row.frame;
    }
  }
  // Ground truth: every marker of every frame, with its position and the cameras that see it.
  for (int f = 0; f < 60; f += 11) {
    const FrameTruth t = world.Truth(f);
    ASSERT_EQ(truth[f].size(), t.scene.markers.size());
    for (size_t m = 0; m < truth[f].size(); ++m) {
      EXPECT_EQ(truth[f][m].label, t.scene.markers[m].label);
      EXPECT_LT((truth[f][m].position - t.scene.markers[m].position).norm(), 1e-6);
      EXPECT_EQ(truth[f][m].visible_cameras, t.VisibleCameras(m, world.rig()));
    }
  }
  fs::remove_all(dir);
}

TEST(Synth, SameSeedGivesTheSameRecording) {
  const SyntheticWorld a(SmallDemoRig(), Options(), 120);
  const SyntheticWorld b(SmallDemoRig(), Options(), 120);
  const fs::path da = Temp("seed_a"), db = Temp("seed_b");
  SynthOptions so;
  so.seconds = 0.25;
  WriteSyntheticRecording(a, da.string(), so);
  WriteSyntheticRecording(b, db.string(), so);
  for (const char* f : {"session.yaml", "frames.csv", "ground_truth.csv", "cam0.mkv", "cam5.mkv"})
    EXPECT_TRUE(ReadAll(da / f) == ReadAll(db / f)) << f << " differs";
  fs::remove_all(da);
  fs::remove_all(db);
}

TEST(Synth, WithoutVideoWritesRowsAndTruth) {
  const SyntheticWorld world(SmallDemoRig(), Options(), 120);
  const fs::path dir = Temp("novideo");
  SynthOptions so;
  so.seconds = 0.1;
  so.video = false;
  WriteSyntheticRecording(world, dir.string(), so);
  const RecordingReader r = RecordingReader::Open(dir.string());
  EXPECT_FALSE(r.has_video());
  EXPECT_TRUE(r.has_truth());
  EXPECT_EQ(r.rows().size(), 12u * 6);
  EXPECT_FALSE(fs::exists(dir / "cam0.mkv"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace yubi
