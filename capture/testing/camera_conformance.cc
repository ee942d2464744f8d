#include "capture/testing/camera_conformance.h"

#include <initializer_list>

namespace yubi {

void CameraConformance::SetUp() {
  backend_ = GetParam().make();
  ASSERT_NE(backend_, nullptr) << GetParam().name << ": no backend";
}

std::unique_ptr<Camera> CameraConformance::MakeCamera() {
  std::unique_ptr<Camera> cam = backend_->Make();
  EXPECT_NE(cam, nullptr) << GetParam().name << ": Make() gave no camera";
  return cam;
}

std::string ConformanceCaseName(const ::testing::TestParamInfo<ConformanceCase>& info) {
  return info.param.name;
}

namespace {

enum class Call { kOpen, kConfigure, kStart, kStop, kReopen, kTrigger };

const char* CallName(Call c) {
  switch (c) {
    case Call::kOpen:
      return "Open";
    case Call::kConfigure:
      return "Configure";
    case Call::kStart:
      return "Start";
    case Call::kStop:
      return "Stop";
    case Call::kReopen:
      return "Reopen";
    case Call::kTrigger:
      return "Trigger";
  }
  return "?";
}

Status Do(Camera& cam, Call c, const CameraSettings& s) {
  switch (c) {
    case Call::kOpen:
      return cam.Open();
    case Call::kConfigure:
      return cam.Configure(s);
    case Call::kStart:
      return cam.Start();
    case Call::kStop:
      return cam.Stop();
    case Call::kReopen:
      return cam.Reopen();
    case Call::kTrigger:
      return cam.Trigger();
  }
  return Status::Error("?");
}

// Each call is refused in the camera's state with the table's message, and leaves it there.
void ExpectRefused(Camera& cam, std::initializer_list<Call> calls, const CameraSettings& s) {
  const CameraState before = cam.state();
  for (Call c : calls) {
    const Status st = Do(cam, c, s);
    EXPECT_FALSE(st) << CallName(c) << " while " << CameraStateName(before);
    const std::string want =
        cam.name() + ": " + CallName(c) + " not allowed while " + CameraStateName(before);
    EXPECT_EQ(st.message, want);
    EXPECT_EQ(cam.state(), before) << CallName(c) << " changed the state";
  }
}

void ExpectOk(const Status& s) { EXPECT_TRUE(s) << s.message; }

// Grabs until a frame comes (a few timeouts or damaged frames are allowed); checks it.
void ExpectFrame(Camera& cam, Frame* f) {
  GrabStatus g = GrabStatus::kTimeout;
  for (int i = 0; i < 20 && (g == GrabStatus::kTimeout || g == GrabStatus::kIncomplete); ++i)
    g = cam.Grab(1000, f);
  ASSERT_EQ(g, GrabStatus::kFrame) << cam.name() << " in state " << CameraStateName(cam.state());
  EXPECT_EQ(f->camera, cam.index());
  EXPECT_EQ(f->width, cam.actual().width);
  EXPECT_EQ(f->height, cam.actual().height);
  EXPECT_TRUE(f->pixels != nullptr || f->observations != nullptr);
  EXPECT_EQ(cam.state(), CameraState::kStreaming);
}

}  // namespace

TEST_P(CameraConformance, ClosedAllowsOnlyOpenAndClose) {
  auto cam = MakeCamera();
  ASSERT_NE(cam, nullptr);
  const CameraSettings s = backend_->Settings();
  EXPECT_EQ(cam->state(), CameraState::kClosed);
  ExpectRefused(*cam, {Call::kConfigure, Call::kStart, Call::kStop, Call::kReopen, Call::kTrigger},
                s);
  Frame f;
  EXPECT_EQ(cam->Grab(10, &f), GrabStatus::kStopped);
  cam->Close();  // closing a closed camera does nothing
  EXPECT_EQ(cam->state(), CameraState::kClosed);
  ExpectOk(cam->Open());
  EXPECT_EQ(cam->state(), CameraState::kOpen);
}

TEST_P(CameraConformance, OpenAllowsOnlyConfigure) {
  auto cam = MakeCamera();
  ASSERT_NE(cam, nullptr);
  const CameraSettings s = backend_->Settings();
  ASSERT_TRUE(cam->Open());
  ExpectRefused(*cam, {Call::kOpen, Call::kStart, Call::kStop, Call::kReopen, Call::kTrigger}, s);
  Frame f;
  EXPECT_EQ(cam->Grab(10, &f), GrabStatus::kStopped);
  ExpectOk(cam->Configure(s));
  EXPECT_EQ(cam->state(), CameraState::kConfigured);
  EXPECT_GT(cam->actual().width, 0);
  EXPECT_GT(cam->actual().height, 0);
}

TEST_P(CameraConformance, ConfigureAgainWhileConfiguredOrStopped) {
  auto cam = MakeCamera();
  ASSERT_NE(cam, nullptr);
  const CameraSettings s = backend_->Settings();
  ASSERT_TRUE(cam->Open());
  ASSERT_TRUE(cam->Configure(s));
  ExpectRefused(*cam, {Call::kOpen, Call::kStop, Call::kReopen, Call::kTrigger}, s);
  ExpectOk(cam->Configure(s));
  EXPECT_EQ(cam->state(), CameraState::kConfigured);
  ASSERT_TRUE(cam->Start());
  Frame f;
  ExpectFrame(*cam, &f);
  ASSERT_TRUE(cam->Stop());
  ExpectOk(cam->Configure(s));
  EXPECT_EQ(cam->state(), CameraState::kConfigured);
  ExpectOk(cam->Start());
  ExpectFrame(*cam, &f);
}

TEST_P(CameraConformance, StreamingDeliversFramesAndRefusesSetup) {
  auto cam = MakeCamera();
  ASSERT_NE(cam, nullptr);
  cam->set_index(3);
  const CameraSettings s = backend_->Settings();
  ASSERT_TRUE(cam->Open());
  ASSERT_TRUE(cam->Configure(s));
  ExpectOk(cam->Start());
  EXPECT_EQ(cam->state(), CameraState::kStreaming);
  ExpectRefused(*cam, {Call::kOpen, Call::kConfigure, Call::kStart, Call::kReopen}, s);
  Frame f;
  uint64_t last = 0;
  for (int i = 0; i < 3; ++i) {
    ExpectFrame(*cam, &f);
    EXPECT_EQ(f.camera, 3);
    if (i > 0) {
      EXPECT_GT(f.frame_id, last) << "frame ids increase";
    }
    last = f.frame_id;
  }
}

TEST_P(CameraConformance, StopThenStartAgain) {
  auto cam = MakeCamera();
  ASSERT_NE(cam, nullptr);
  const CameraSettings s = backend_->Settings();
  ASSERT_TRUE(cam->Open());
  ASSERT_TRUE(cam->Configure(s));
  ASSERT_TRUE(cam->Start());
  Frame f;
  ExpectFrame(*cam, &f);
  ExpectOk(cam->Stop());
  EXPECT_EQ(cam->state(), CameraState::kStopped);
  ExpectRefused(*cam, {Call::kOpen, Call::kStop, Call::kReopen, Call::kTrigger}, s);
  EXPECT_EQ(cam->Grab(10, &f), GrabStatus::kStopped);
  ExpectOk(cam->Start());
  EXPECT_EQ(cam->state(), CameraState::kStreaming);
  ExpectFrame(*cam, &f);
}

TEST_P(CameraConformance, CloseFromEveryStateThenOpenAgain) {
  auto cam = MakeCamera();
  ASSERT_NE(cam, nullptr);
  const CameraSettings s = backend_->Settings();
  Frame f;
  for (CameraState target : {CameraState::kOpen, CameraState::kConfigured, CameraState::kStreaming,
                             CameraState::kStopped}) {
    SCOPED_TRACE(CameraStateName(target));
    ASSERT_TRUE(cam->Open());
    if (target != CameraState::kOpen) {
      ASSERT_TRUE(cam->Configure(s));
    }
    if (target == CameraState::kStreaming || target == CameraState::kStopped) {
      ASSERT_TRUE(cam->Start());
      ExpectFrame(*cam, &f);
    }
    if (target == CameraState::kStopped) {
      ASSERT_TRUE(cam->Stop());
    }
    ASSERT_EQ(cam->state(), target);
    cam->Close();
    EXPECT_EQ(cam->state(), CameraState::kClosed);
    EXPECT_EQ(cam->Grab(10, &f), GrabStatus::kStopped);
  }
  // Everything was released: the camera streams again.
  ASSERT_TRUE(cam->Open());
  ASSERT_TRUE(cam->Configure(s));
  ASSERT_TRUE(cam->Start());
  ExpectFrame(*cam, &f);
}

TEST_P(CameraConformance, FailedOpenStaysClosed) {
  auto cam = backend_->MakeUnopenable();
  if (cam == nullptr) {
    GTEST_SKIP() << GetParam().name << " has no camera that fails to open";
  }
  const Status st = cam->Open();
  EXPECT_FALSE(st);
  EXPECT_NE(st.message.find(cam->name()), std::string::npos) << st.message;
  EXPECT_EQ(cam->state(), CameraState::kClosed);
  ExpectRefused(*cam, {Call::kConfigure, Call::kStart, Call::kStop, Call::kReopen}, {});
  cam->Close();
  EXPECT_EQ(cam->state(), CameraState::kClosed);
}

TEST_P(CameraConformance, LostCameraLeavesOnlyByReopenOrClose) {
  auto cam = MakeCamera();
  ASSERT_NE(cam, nullptr);
  const CameraSettings s = backend_->Settings();
  ASSERT_TRUE(cam->Open());
  ASSERT_TRUE(cam->Configure(s));
  const int width = cam->actual().width, height = cam->actual().height;
  ASSERT_TRUE(cam->Start());
  Frame f;
  ExpectFrame(*cam, &f);
  if (!backend_->Unplug(cam.get())) {
    GTEST_SKIP() << GetParam().name << " cannot be unplugged in a test";
  }
  EXPECT_EQ(cam->Grab(1000, &f), GrabStatus::kLost);
  ASSERT_EQ(cam->state(), CameraState::kLost);
  EXPECT_EQ(cam->Grab(10, &f), GrabStatus::kLost);
  ExpectRefused(*cam, {Call::kOpen, Call::kConfigure, Call::kStart, Call::kTrigger}, s);
  // Stop: nothing streams; the camera stays lost, for Reopen to bring back.
  ExpectOk(cam->Stop());
  EXPECT_EQ(cam->state(), CameraState::kLost);
  // Still away: Reopen fails and the camera stays lost.
  const Status away = cam->Reopen();
  EXPECT_FALSE(away);
  EXPECT_NE(away.message.find(cam->name()), std::string::npos) << away.message;
  EXPECT_EQ(cam->state(), CameraState::kLost);
  backend_->Replug(cam.get());
  ExpectOk(cam->Reopen());
  EXPECT_EQ(cam->state(), CameraState::kConfigured);
  EXPECT_EQ(cam->actual().width, width);
  EXPECT_EQ(cam->actual().height, height);
  ExpectOk(cam->Start());
  ExpectFrame(*cam, &f);
  // And a lost camera closes like any other.
  ASSERT_TRUE(backend_->Unplug(cam.get()));
  EXPECT_EQ(cam->Grab(1000, &f), GrabStatus::kLost);
  cam->Close();
  EXPECT_EQ(cam->state(), CameraState::kClosed);
}

}  // namespace yubi
