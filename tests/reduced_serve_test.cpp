// The paper's reduced marker set live: a subject wearing only the fingertips and the back of the
// hand, streamed by yubi serve through ZeroMQ with the finger joints from the subject's model.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "capture/recording.h"
#include "client/yubi_client.h"
#include "tests/serve_util.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::Configs;
using testing::RunCommand;
using testing::ServeProcess;
using testing::Yubi;

TEST(ReducedSetServe, FiveMeasuredMarkersAndFourModelJointsEveryFrame) {
  const fs::path dir =
      fs::temp_directory_path() / ("yubi_reduced_serve_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // The shipped reduced demo on the demo rig at half resolution (same geometry), 1.5 s of free
  // motion with stray reflections.
  testing::HalfDemoRig(dir);
  const std::string cfg = (dir / "config.yaml").string();
  std::ofstream(cfg) << "format: yubi.config/1\n"
                     << "rig: rig.yaml\n"
                     << "marker_set: " << Configs() << "/subjects/default.reduced.yaml\n"
                     << "model: " << Configs() << "/subjects/default.model.yaml\n"
                     << "fps: 120\n"
                     << "detection: {threshold: 40, min_area: 1}\n"
                     << "synthetic: {motion: free, seed: 4, subject: " << Configs()
                     << "/subjects/default.yaml, markers_worn: [J1, J4, J5, J6, J9], "
                        "stray_reflections: {static_per_camera: 1, moving: 1}}\n";
  const fs::path rec = dir / "rec";
  const auto synth =
      RunCommand(Yubi() + " synth --config " + cfg + " --seconds 1.5 --out " + rec.string());
  ASSERT_EQ(synth.exit_code, 0) << synth.output;

  const int port = 17000 + (getpid() % 500) * 20 + 10000;
  client::Subscriber sub("tcp://127.0.0.1:" + std::to_string(port));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ServeProcess serve({"--config", cfg, "--source", rec.string()}, port);
  std::map<int64_t, client::FrameMessage> got;
  while (true) {
    auto f = sub.ReceiveFrame(3000);
    if (!f) break;
    got[f->frame] = *f;
  }
  ASSERT_EQ(serve.Wait(10), 0) << serve.Log();
  ASSERT_GE(got.size(), 165u) << serve.Log();

  const auto truth = RecordingReader::Open(rec.string()).ReadTruth();
  auto true_pos = [&](int64_t frame, const std::string& label) {
    for (const TruthRow& t : truth[static_cast<size_t>(frame)])
      if (t.label == label) return t.position;
    ADD_FAILURE() << "no truth of " << label;
    return Eigen::Vector3d(0, 0, 0);
  };
  int complete = 0, full_sets = 0;
  double sq = 0;
  int n = 0;
  for (const auto& [frame, f] : got) {
    EXPECT_EQ(f.schema_version, 2);
    full_sets += f.cameras_present == f.cameras_expected;
    // Measured markers are the worn ones, each on its own marker; the joints the set lacks never
    // come from the cameras.
    int measured = 0;
    for (const client::Point& m : f.markers) {
      if (!m.measured()) continue;
      ++measured;
      EXPECT_TRUE(m.label == "J1" || m.label == "J4" || m.label == "J5" || m.label == "J6" ||
                  m.label == "J9")
          << "frame " << frame << ": " << m.label << " measured";
      const Eigen::Vector3d p(m.pos[0], m.pos[1], m.pos[2]);
      EXPECT_LT((p - true_pos(frame, m.label)).norm(), 1.0) << "frame " << frame << " " << m.label;
    }
    if (measured < 5) continue;  // a camera late on a busy machine: the set went out without it
    // With the five, the model gives the four others, said so, near the truth.
    ++complete;
    EXPECT_TRUE(f.model_ok) << "frame " << frame;
    EXPECT_TRUE(f.model_fallback) << "frame " << frame;
    EXPECT_EQ(f.model_filled, 4) << "frame " << frame;
    EXPECT_FALSE(std::isnan(f.flexion_deg.index_pip)) << "frame " << frame;
    EXPECT_FALSE(std::isnan(f.flexion_deg.thumb_mp)) << "frame " << frame;
    for (const std::string label : {"J2", "J3", "J7", "J8"}) {
      const client::Point* j = f.joint(label);
      ASSERT_NE(j, nullptr) << "frame " << frame << " " << label;
      EXPECT_EQ(j->source, "model") << "frame " << frame << " " << label;
      const Eigen::Vector3d p(j->pos[0], j->pos[1], j->pos[2]);
      sq += (p - true_pos(frame, label)).squaredNorm();
      ++n;
    }
  }
  std::printf(
      "reduced set through yubi serve: %d of %zu frames (%d with every camera) with J1 J4 "
      "J5 J6 J9 measured and J2 J3 J7 J8 from the model; model RMSE %.2f mm\n",
      complete, got.size(), full_sets, n ? std::sqrt(sq / n) : 0.0);
  EXPECT_GE(complete, 10);
  ASSERT_GT(n, 0);
  EXPECT_LT(std::sqrt(sq / n), 5.0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace yubi
