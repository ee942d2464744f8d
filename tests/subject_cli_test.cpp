// `yubi calibrate subject` as a user runs it for the reduced marker set: a short synthetic
// range-of-motion capture of the full set (its markers at their true positions, as the demo
// subject's was made) gives the subject's segment lengths, model and reduced set with where the
// fingertips can be; bad options are refused, naming them.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "model/model.h"
#include "tests/cli_util.h"
#include "tracking/marker_set.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::Yubi;

class SubjectCli : public testing::TempDirTest {};

std::string Configs() { return std::string(YUBI_SOURCE_DIR) + "/configs"; }

// A synthetic recording's ground truth as a markers CSV: the hand's markers seen by two or more
// cameras, at their true positions.
int TruthToMarkersCsv(const std::string& truth, const std::string& out) {
  std::ifstream in(truth);
  std::ofstream os(out);
  os << "frame,timestamp_ns,label,x,y,z\n";
  std::string line;
  std::getline(in, line);  // frame,timestamp_ns,label,x,y,z,visible_cameras
  int rows = 0;
  while (std::getline(in, line)) {
    const size_t cams = line.rfind(',');
    const std::string visible = line.substr(cams + 1);
    const size_t label = line.find(',', line.find(',') + 1) + 1;
    if (line[label] != 'J' || visible.find(';') == std::string::npos) continue;
    os << line.substr(0, cams) << "\n";
    ++rows;
  }
  return rows;
}

TEST_F(SubjectCli, OneCaptureGivesTheSubjectsReducedSet) {
  auto r =
      RunCommand(Yubi() + " synth --config " + Configs() +
                 "/demo.yaml --motion free --seconds 20 --seed 21 --no-video --out " + P("rom"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_GT(TruthToMarkersCsv(P("rom/ground_truth.csv"), P("rom.csv")), 10000);
  const std::string base = Yubi() + " calibrate subject --markers " + P("rom.csv") + " --config " +
                           Configs() + "/demo.yaml --name s21 --out " + P("s21.yaml");
  r = RunCommand(base + " --reduced-set " + Configs() + "/markersets/reduced.yaml --reduced-out " +
                 P("s21.reduced.yaml"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(
      r.output.find("wrote " + P("s21.reduced.yaml") + " (reduced set 'reduced'; workspaces: J1 "),
      std::string::npos)
      << r.output;
  const MarkerSet set = MarkerSet::Load(P("s21.reduced.yaml"));
  ASSERT_EQ(set.workspaces.size(), 2u);
  EXPECT_EQ(set.subject.name, "s21");
  for (const MarkerSet::Workspace& w : set.workspaces) {
    EXPECT_EQ(set.label(w.frame[0]) + set.label(w.frame[1]) + set.label(w.frame[2]), "J4J5J6");
    EXPECT_DOUBLE_EQ(w.radius_mm, 8.0);
    // 20 s of a fingertip wandering, one point per 3 mm cube: hundreds of points, each a
    // fingertip's distance (within the hand's reach) from the back of the hand.
    EXPECT_GT(w.points.size(), 150u) << set.label(w.marker);
    for (const auto& p : w.points) {
      const double d = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]);
      EXPECT_GT(d, 20.0);
      EXPECT_LT(d, 200.0);
    }
  }
  EXPECT_TRUE(fs::exists(P("s21.yaml")));
  EXPECT_TRUE(fs::exists(P("s21.model.yaml")));
  // The fallback (what the reduced set streams): its degree chosen on the held-out frames, its
  // figures, and both models' flexion, as the model file has them.
  const RegressionModel model = RegressionModel::Load(P("s21.model.yaml"));
  ASSERT_TRUE(model.fallback);
  EXPECT_NE(r.output.find("# the fallback's degree, chosen on the held-out frames: RMS (mm) of J2, "
                          "J3, J7, J8 at degree 1: "),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("# the fallback (the reduced set's model, degree " +
                          std::to_string(model.fallback->degree) + "), held-out frames"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("model,index_mp,index_pip,index_dip,thumb_cm,thumb_mp,thumb_ip\nmain,"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("\nfallback,"), std::string::npos) << r.output;
  r = RunCommand(base + " --fallback-degree 5");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--fallback-degree"), std::string::npos) << r.output;

  // Bad options: each refused, naming it; nothing half-written.
  r = RunCommand(base + " --reduced-out " + P("x.yaml"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--reduced-set"), std::string::npos) << r.output;
  r = RunCommand(base + " --reduced-set " + Configs() + "/markersets/reduced.yaml --reduced-out " +
                 P("x.yaml") + " --workspace-radius 0");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("--workspace-radius"), std::string::npos) << r.output;
  r = RunCommand(base + " --reduced-set " + P("missing.yaml") + " --reduced-out " + P("x.yaml"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("missing.yaml"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(P("x.yaml")));
}

}  // namespace
}  // namespace yubi
