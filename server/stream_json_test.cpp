// The stream's messages against docs/protocol.md (every field the service writes is documented,
// with the documented type, and every documented field is written) and against the clients that
// read them: the C++ client parses them back to the values they were built from, the Python client
// prints them.
#include "server/stream_json.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "client/yubi_client.h"
#include "model/model.h"

namespace yubi {
namespace {

using nlohmann::json;
constexpr double kRad = M_PI / 180.0;

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The ```json example that follows `heading` in docs/protocol.md.
json DocExample(const std::string& heading) {
  const std::string doc = ReadFile(std::string(YUBI_SOURCE_DIR) + "/docs/protocol.md");
  const size_t h = doc.find(heading);
  EXPECT_NE(h, std::string::npos) << "docs/protocol.md has no '" << heading << "'";
  const size_t start = doc.find("```json\n", h);
  const size_t end = doc.find("```", start + 8);
  EXPECT_NE(start, std::string::npos);
  return json::parse(doc.substr(start + 8, end - start - 8));
}

std::string TypeName(const json& j) {
  if (j.is_number()) return "number";
  if (j.is_boolean()) return "boolean";
  if (j.is_string()) return "string";
  if (j.is_null()) return "null";
  if (j.is_array()) return "array";
  return "object";
}

// path → the JSON types seen there. Array elements are `path[]`; the keys of the objects at
// `dynamic` paths (camera names, fingertip labels) are `*`.
using Schema = std::map<std::string, std::set<std::string>>;
void Collect(const json& j, const std::string& path, const std::set<std::string>& dynamic,
             Schema* out) {
  (*out)[path].insert(TypeName(j));
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string key = dynamic.count(path) ? "*" : it.key();
      Collect(it.value(), path.empty() ? key : path + "." + key, dynamic, out);
    }
  } else if (j.is_array()) {
    for (const json& e : j) Collect(e, path + "[]", dynamic, out);
  }
}

// Every path of `messages` is documented with its type (null where `nullable` says the docs allow
// it), and every documented path appears in one of them.
void ExpectMatchesDocs(const std::vector<json>& messages, const json& doc,
                       const std::set<std::string>& dynamic,
                       const std::set<std::string>& nullable) {
  Schema documented, written;
  Collect(doc, "", dynamic, &documented);
  for (const json& m : messages) Collect(m, "", dynamic, &written);
  for (const auto& [path, types] : written) {
    auto d = documented.find(path);
    if (d == documented.end()) {
      ADD_FAILURE() << "'" << path << "' is written but not in docs/protocol.md's example";
      continue;
    }
    for (const std::string& t : types) {
      const bool allowed = d->second.count(t) || (t == "null" && nullable.count(path));
      EXPECT_TRUE(allowed) << "'" << path << "' is written as " << t
                           << ", which docs/protocol.md does not give it";
    }
  }
  for (const auto& [path, types] : documented)
    EXPECT_TRUE(written.count(path))
        << "docs/protocol.md documents '" << path << "', which is never written";
}

Eigen::Vector3d Step(const Eigen::Vector3d& from, double heading_deg, double length) {
  return from + length * Eigen::Vector3d(std::cos(heading_deg * kRad),
                                         -std::sin(heading_deg * kRad),
                                         0.3 * std::sin(heading_deg * kRad));
}

// A right hand's nine markers (mm), the index bent at MP 30°, PIP 50°, DIP 20° and the thumb out of
// its plane; measured by four cameras each, but for J3 (hidden) and an unlabelled stray.
MarkerFrame Hand() {
  std::array<Eigen::Vector3d, kNumJoints> p;
  p[5] = Eigen::Vector3d(0, 0, 0);
  p[3] = Eigen::Vector3d(70, 2, 1);
  p[2] = Step(p[3], 30, 45);
  p[1] = Step(p[2], 80, 28);
  p[0] = Step(p[1], 100, 21);
  p[4] = Eigen::Vector3d(20, 0, -20);
  p[6] = p[4] + Eigen::Vector3d(40, -5, -25);
  p[7] = p[6] + Eigen::Vector3d(25, -6, -15);
  p[8] = p[7] + Eigen::Vector3d(18, -8, -10);
  MarkerFrame f;
  f.frame = 1234;
  f.timestamp_ns = 10283333333;
  for (int j = 0; j < kNumJoints; ++j) {
    if (j == 2) continue;
    MarkerPoint m;
    m.label = JointLabel(j);
    m.position = p[static_cast<size_t>(j)];
    m.residual_mm = 0.011 * (j + 1);
    m.cameras = 4;
    f.points.push_back(m);
  }
  MarkerPoint stray;
  stray.label = "unlabeled";
  stray.position = Eigen::Vector3d(-100.25, 40.5, 310.125);
  stray.residual_mm = 0.03;
  stray.cameras = 2;
  f.points.push_back(stray);
  return f;
}

FrameSet Set(int64_t frame, int64_t timestamp_ns, int present) {
  FrameSet s;
  s.frame = frame;
  s.timestamp_ns = timestamp_ns;
  s.cameras.resize(6);
  s.present = present;
  s.expected = 6;
  s.dropped_sets = frame == 1235 ? 3 : 0;  // three sets dropped (overload) before frame 1235
  return s;
}

const client::Point* Find(const std::vector<client::Point>& points, const std::string& label) {
  for (const auto& p : points)
    if (p.label == label) return &p;
  return nullptr;
}

class StreamJson : public ::testing::Test {
 protected:
  void SetUp() override {
    model_ =
        RegressionModel::Load(std::string(YUBI_SOURCE_DIR) + "/configs/models/noda-table1.yaml");
    options_.angles = model_.angle_convention;
    options_.model = true;
    // Frame 1234: the model fills the hidden J3. Frame 1235: the index tip is hidden too, and the
    // model (whose input it is) cannot be applied.
    frame_ = Hand();
    EstimateHandJoints(&model_, &frame_, &hand_);
    no_tip_ = Hand();
    no_tip_.points.erase(no_tip_.points.begin());  // J1
    EstimateHandJoints(&model_, &no_tip_, &hand_no_tip_);
    json_ = FrameJson(Set(1234, 10283333333, 6), frame_, hand_, 140, options_);
    json_no_tip_ = FrameJson(Set(1235, 10287500000, 5), no_tip_, hand_no_tip_, 155, options_);
  }
  RegressionModel model_;
  FrameJsonOptions options_;
  MarkerFrame frame_, no_tip_;
  HandJoints hand_, hand_no_tip_;
  std::string json_, json_no_tip_;
};

TEST_F(StreamJson, FrameHasEveryDocumentedFieldWithItsType) {
  ASSERT_TRUE(hand_.estimate.ok) << hand_.estimate.reason;
  ASSERT_FALSE(hand_no_tip_.estimate.ok);
  ASSERT_EQ(hand_.source[2], PointSource::kModel);
  const json a = json::parse(json_), b = json::parse(json_no_tip_);
  ExpectMatchesDocs({a, b}, DocExample("### Topic `frame`"), {"fingertips"},
                    {"flexion_deg.index_mp", "flexion_deg.index_pip", "flexion_deg.index_dip",
                     "flexion_deg.thumb_cm", "flexion_deg.thumb_mp", "flexion_deg.thumb_ip",
                     "model.rms_error_mm"});
  EXPECT_EQ(a["schema"], "yubi.frame/2");
  EXPECT_EQ(a["cameras"]["expected"], 6);
  EXPECT_EQ(b["cameras"]["present"], 5);
  EXPECT_EQ(a["dropped_sets"], 0);
  EXPECT_EQ(b["dropped_sets"], 3);
  // The filled J3 as docs/protocol.md has it: no residual, no cameras, filled, source model.
  for (const json& m : a["markers"]) {
    if (m["label"] != "J3") continue;
    EXPECT_TRUE(m["residual_mm"].is_null());
    EXPECT_EQ(m["cameras"], 0);
    EXPECT_EQ(m["filled"], true);
    EXPECT_EQ(m["source"], "model");
  }
  EXPECT_EQ(b["joints_missing"], hand_no_tip_.estimate.reason);
  EXPECT_FALSE(a.contains("joints_missing"));
  // Without a tip no angles of it; without a model no model fields.
  EXPECT_FALSE(b["fingertips"].contains("J1"));
  EXPECT_TRUE(b["fingertips"]["J9"].contains("angles_deg"));
  FrameJsonOptions no_model = options_;
  no_model.model = false;
  const json c = json::parse(FrameJson(Set(7, 0, 6), no_tip_, hand_no_tip_, 1, no_model));
  EXPECT_FALSE(c.contains("model"));
  EXPECT_FALSE(c.contains("joints_missing"));
}

TEST_F(StreamJson, TheCppClientReadsBackWhatWasBuilt) {
  const client::FrameMessage f = client::Subscriber::ParseFrame(json_);
  EXPECT_EQ(f.schema_version, 2);
  EXPECT_EQ(f.frame, 1234);
  EXPECT_EQ(f.timestamp_ns, 10283333333);
  EXPECT_EQ(f.latency_us, 140);
  EXPECT_EQ(f.cameras_expected, 6);
  EXPECT_EQ(f.cameras_present, 6);
  ASSERT_EQ(f.markers.size(), 9u);  // eight measured and J3 filled
  ASSERT_EQ(f.unlabeled.size(), 1u);
  EXPECT_NEAR(f.unlabeled[0].pos[2], 310.125, 1e-3);
  EXPECT_NEAR(f.unlabeled[0].residual_mm, 0.03, 1e-3);
  EXPECT_EQ(f.unlabeled[0].cameras, 2);
  for (const MarkerPoint& p : frame_.points) {
    if (p.label == "unlabeled") continue;
    const client::Point* q = Find(f.markers, p.label);
    ASSERT_NE(q, nullptr) << p.label;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(q->pos[k], p.position[k], 5e-4) << p.label;
    EXPECT_EQ(q->measured(), !p.filled) << p.label;
    EXPECT_EQ(q->source, PointSourceName(p.source)) << p.label;
    if (!p.filled) {
      EXPECT_NEAR(q->residual_mm, p.residual_mm, 5e-4) << p.label;
      EXPECT_EQ(q->cameras, 4);
    }
  }
  // Joints: measured or model-filled, with the model's estimate and its error where measured.
  ASSERT_EQ(f.joints.size(), static_cast<size_t>(kNumOutputJoints));
  for (int k = 0; k < kNumOutputJoints; ++k) {
    const int j = kOutputJoints[k] - 1;
    const client::Point* q = f.joint(JointLabel(j));
    ASSERT_NE(q, nullptr) << JointLabel(j);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(q->pos[i], hand_.markers.pos[j][i], 5e-4) << JointLabel(j);
      EXPECT_NEAR(q->model_pos[i], hand_.estimate.joints[k][i], 5e-4) << JointLabel(j);
    }
    if (std::isfinite(hand_.error_mm[k])) {
      EXPECT_NEAR(q->model_error_mm, hand_.error_mm[k], 5e-4) << JointLabel(j);
    } else {
      EXPECT_TRUE(std::isnan(q->model_error_mm)) << JointLabel(j);
    }
  }
  EXPECT_NEAR(f.flexion_deg.index_mp, hand_.flexion_deg[0], 5e-4);
  EXPECT_NEAR(f.flexion_deg.thumb_ip, hand_.flexion_deg[5], 5e-4);
  EXPECT_TRUE(f.model_ok);
  EXPECT_EQ(f.model_fallback, hand_.estimate.fallback);
  EXPECT_EQ(f.model_filled, 1);
  EXPECT_NEAR(f.model_rms_error_mm, hand_.rms_error_mm, 5e-4);
  // The frame the model could not be applied to.
  const client::FrameMessage g = client::Subscriber::ParseFrame(json_no_tip_);
  EXPECT_FALSE(g.model_ok);
  EXPECT_EQ(g.marker("J1"), nullptr);
  EXPECT_EQ(g.marker("J3"), nullptr);  // hidden, and no model estimate to fill it with
  EXPECT_TRUE(std::isnan(g.flexion_deg.index_dip));
}

TEST_F(StreamJson, ThePythonClientPrintsIt) {
  if (access("/usr/bin/python3", X_OK) != 0) GTEST_SKIP() << "no /usr/bin/python3";
  const std::string dir =
      std::filesystem::temp_directory_path() / ("yubi_stream_json_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir + "/frame.json") << json_;
  const std::string cmd =
      "/usr/bin/python3 -c 'import json, sys; sys.path.insert(0, sys.argv[1]); "
      "import yubi_client; "
      "print(yubi_client.summary(json.load(open(sys.argv[2]))))' " +
      std::string(YUBI_SOURCE_DIR) + "/tools/clients " + dir + "/frame.json 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), p)) out.append(buf, n);
  const int rc = pclose(p);
  std::filesystem::remove_all(dir);
  if (out.find("No module named 'zmq'") != std::string::npos) GTEST_SKIP() << "no python3-zmq";
  ASSERT_EQ(rc, 0) << out;
  // What the Python client makes of it, from the values the frame was built from.
  std::string want = "frame 1234 latency 140 us";
  char part[128];
  for (const MarkerPoint& m : frame_.points) {
    if (m.label == "unlabeled") continue;
    std::snprintf(part, sizeof(part), " %s%s=(%.1f,%.1f,%.1f)", m.label.c_str(),
                  m.filled ? "*" : "", m.position.x(), m.position.y(), m.position.z());
    want += part;
  }
  want += " | flexion";
  for (int i = 0; i < kNumFlexions; ++i) {
    std::snprintf(part, sizeof(part), " %s=%.0f", FlexionName(i), hand_.flexion_deg[i]);
    want += part;
  }
  std::snprintf(part, sizeof(part), " | model error %.1f mm, 1 filled\n", hand_.rms_error_mm);
  want += part;
  EXPECT_EQ(out, want);
}

RecordingSummary::Camera Recorded(const std::string& name, int64_t ok, int64_t dropped,
                                  int64_t video, int64_t skipped) {
  RecordingSummary::Camera c;
  c.name = name;
  c.ok = ok;
  c.dropped = dropped;
  c.video = video;
  c.skipped = skipped;
  return c;
}

ServiceStatus MakeStatus() {
  ServiceStatus s;
  for (int c = 0; c < 2; ++c) {
    CameraStats cs;
    cs.name = "cam" + std::to_string(c);
    cs.state = c == 0 ? CameraState::kStreaming : CameraState::kLost;
    cs.fps = 119.96;
    cs.frames = 5210 + c;
    cs.dropped = 3;
    cs.lost = c;
    cs.shed = 5 * c;
    cs.error = c == 0 ? "" : "no frame for 2 s";
    s.source.cameras.push_back(cs);
    DetectionTotals d;
    d.threshold = 40;
    d.background = 8.14f;
    d.noise = 2.1734f;
    d.rejected_area = 7;
    d.dropped_over_max = 1;
    s.source.detection.push_back(d);
  }
  s.source.incomplete_sets = 2;
  s.source.late = 1;
  s.source.dropped_sets = 4;
  s.frames = 5208;
  s.latency_us = {120, 210, 480};
  s.fps = 119.94;
  s.pub = "tcp://127.0.0.1:7720";
  s.ctl = "tcp://127.0.0.1:7721";
  return s;
}

TEST(StatusJsonTest, HasEveryDocumentedFieldWithItsTypeAndValue) {
  ServiceStatus s = MakeStatus();
  const json idle = json::parse(StatusJson(s));
  RecordingStatus r;
  r.dir = "session1";
  r.summary.sets = 240;
  r.summary.video_every = 4;
  r.summary.dropped_sets = 0;
  r.summary.cameras = {Recorded("cam0", 240, 0, 60, 1), Recorded("cam1", 238, 2, 59, 0)};
  r.summary.cameras[0].regions = 240;
  r.summary.cameras[1].regions = 238;
  s.recording = r;
  const json rec = json::parse(StatusJson(s));
  ExpectMatchesDocs({idle, rec}, DocExample("### Topic `status`"), {"cameras"}, {});
  EXPECT_FALSE(rec["recording"].contains("error"));  // only when there is one
  s.recording->error = "disk full";
  const json failed = json::parse(StatusJson(s));
  EXPECT_EQ(idle["schema"], "yubi.status/1");
  EXPECT_FALSE(idle.contains("recording"));
  EXPECT_EQ(idle["cameras_streaming"], 1);
  EXPECT_EQ(idle["cameras"]["cam0"]["state"], "streaming");
  EXPECT_EQ(idle["cameras"]["cam1"]["state"], "lost");
  EXPECT_EQ(idle["cameras"]["cam1"]["error"], "no frame for 2 s");
  EXPECT_EQ(idle["cameras"]["cam1"]["frames"], 5211);
  EXPECT_EQ(idle["cameras"]["cam1"]["shed"], 5);
  EXPECT_DOUBLE_EQ(idle["cameras"]["cam0"]["fps"].get<double>(), 120.0);
  EXPECT_DOUBLE_EQ(idle["cameras"]["cam0"]["detection"]["background"].get<double>(), 8.1);
  EXPECT_DOUBLE_EQ(idle["cameras"]["cam0"]["detection"]["noise"].get<double>(), 2.17);
  EXPECT_EQ(idle["cameras"]["cam0"]["detection"]["rejected"]["area"], 7);
  EXPECT_EQ(idle["cameras"]["cam0"]["detection"]["rejected"]["over_max"], 1);
  EXPECT_DOUBLE_EQ(idle["pipeline"]["fps"].get<double>(), 119.9);
  EXPECT_EQ(idle["pipeline"]["frames"], 5208);
  EXPECT_EQ(idle["pipeline"]["incomplete_sets"], 2);
  EXPECT_EQ(idle["pipeline"]["late"], 1);
  EXPECT_EQ(idle["pipeline"]["dropped_sets"], 4);
  EXPECT_EQ(idle["pipeline"]["latency_us"]["p99"], 210);
  EXPECT_EQ(idle["endpoints"]["ctl"], "tcp://127.0.0.1:7721");
  EXPECT_EQ(rec["recording"]["dir"], "session1");
  EXPECT_EQ(rec["recording"]["frames"], 240);
  EXPECT_EQ(rec["recording"]["video_frames"], 119);
  EXPECT_EQ(rec["recording"]["skipped_images"], 1);
  EXPECT_EQ(rec["recording"]["region_frames"], 478);
  EXPECT_EQ(failed["recording"]["error"], "disk full");
  // A camera name that is not UTF-8 is replaced, not thrown on.
  s.source.cameras[0].name = "cam\xff";
  EXPECT_TRUE(json::parse(StatusJson(s)).is_object());
}

TEST(StatusJsonTest, RecordStopReplyHasTheDocumentedFields) {
  RecordingStatus r;
  r.dir = "session1";
  r.summary.sets = 240;
  r.summary.video_every = 4;
  r.summary.video_hz = 60;
  r.summary.video_budget = "measured";
  r.summary.cameras = {Recorded("cam0", 240, 0, 60, 1), Recorded("cam1", 238, 2, 59, 0)};
  const json j = json::parse(RecordStopJson(r));
  // The record-stop row of the control table.
  const std::string doc = ReadFile(std::string(YUBI_SOURCE_DIR) + "/docs/protocol.md");
  const size_t row = doc.find("| `{\"cmd\": \"record-stop\"}` |");
  ASSERT_NE(row, std::string::npos);
  const std::string text = doc.substr(row, doc.find('\n', row) - row);
  for (auto it = j.begin(); it != j.end(); ++it)
    EXPECT_NE(text.find("\"" + it.key() + "\""), std::string::npos)
        << "record-stop's '" << it.key() << "' is not in docs/protocol.md";
  for (auto it = j["cameras"]["cam0"].begin(); it != j["cameras"]["cam0"].end(); ++it)
    EXPECT_NE(text.find("\"" + it.key() + "\""), std::string::npos)
        << "record-stop's cameras.*." << it.key() << " is not in docs/protocol.md";
  EXPECT_EQ(j["ok"], true);
  EXPECT_EQ(j["frames"], 240);
  EXPECT_EQ(j["skipped_images"], 1);
  EXPECT_EQ(j["dropped_images"], 1);
  EXPECT_EQ(j["cameras"]["cam1"]["dropped"], 2);
  EXPECT_EQ(j["cameras"]["cam1"]["video"], 59);
}

TEST(StatusJsonTest, CameraNodesAreAsDocumented) {
  ServiceStatus s = MakeStatus();
  s.source.camera_node = {"left", ""};
  SourceStatus::Node n;
  n.name = "left";
  n.endpoint = "tcp://10.0.0.2:7730";
  n.live = true;
  n.silent_s = 0.0041;
  n.cameras = {"cam0"};
  n.fps = 239.96;
  n.messages = 48211;
  n.bytes = 51234880;
  n.node_latency_us = 410.4;
  n.clock_offset_us = 152.34;
  n.clock_drift_ppm = 0.413;
  n.clock_ok = true;
  s.source.nodes.push_back(n);
  n.name = "right";
  n.live = false;
  n.errors = 2;
  n.last_error = "node 'right' (tcp://10.0.0.3:7730): message refused: not MessagePack";
  n.clock_ok = false;
  n.clock_jumps = 1;
  n.clock_rejected = 7;
  n.lost_messages = 3;
  n.rejoins = 1;
  s.source.nodes.push_back(n);
  const json j = json::parse(StatusJson(s));
  ExpectMatchesDocs({json{{"nodes", j["nodes"]}}}, DocExample("### Camera nodes in `status`"),
                    {"nodes"}, {});
  EXPECT_EQ(j["cameras"]["cam0"]["node"], "left");
  EXPECT_FALSE(j["cameras"]["cam1"].contains("node"));  // this computer's camera
  EXPECT_EQ(j["nodes"]["left"]["cameras"], json({"cam0"}));
  EXPECT_DOUBLE_EQ(j["nodes"]["left"]["fps"].get<double>(), 240.0);
  EXPECT_DOUBLE_EQ(j["nodes"]["left"]["clock"]["offset_us"].get<double>(), 152.3);
  EXPECT_DOUBLE_EQ(j["nodes"]["left"]["clock"]["drift_ppm"].get<double>(), 0.41);
  EXPECT_EQ(j["nodes"]["right"]["live"], false);
  EXPECT_EQ(j["nodes"]["right"]["clock"]["ok"], false);
  EXPECT_EQ(j["nodes"]["right"]["clock"]["rejected"], 7);
  EXPECT_EQ(j["nodes"]["right"]["lost_messages"], 3);
  // Without nodes there is no `nodes`.
  EXPECT_FALSE(json::parse(StatusJson(MakeStatus())).contains("nodes"));
}

}  // namespace
}  // namespace yubi
