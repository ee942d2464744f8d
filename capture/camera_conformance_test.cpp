// The camera state table (camera.h) for the scripted test camera and the playback backend; the
// V4L2, Aravis and synthetic backends run the same suite in their own tests.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>

#include "capture/playback/playback_camera.h"
#include "capture/recording.h"
#include "capture/testing/camera_conformance.h"
#include "capture/testing/scripted_camera.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

class ScriptedBackend : public ConformanceBackend {
 public:
  std::unique_ptr<Camera> Make() override {
    std::vector<ScriptedStep> steps;
    for (uint64_t k = 0; k < 200; ++k)
      steps.push_back(ScriptedStep::FrameAt(k, 1000 + k, 1000 + k, static_cast<uint8_t>(k)));
    auto cam = std::make_unique<ScriptedCamera>("scripted", std::move(steps), 32, 24);
    cam->ReleaseAll();
    return cam;
  }
  std::unique_ptr<Camera> MakeUnopenable() override {
    auto cam = std::make_unique<ScriptedCamera>("scripted", std::vector<ScriptedStep>{});
    cam->Unplug();
    return cam;
  }
  bool Unplug(Camera* camera) override {
    static_cast<ScriptedCamera*>(camera)->Unplug();
    return true;
  }
  void Replug(Camera* camera) override { static_cast<ScriptedCamera*>(camera)->Replug(); }
};

// A small recording of one camera made for each test, and one without video (which cannot open).
class PlaybackBackend : public ConformanceBackend {
 public:
  PlaybackBackend() {
    std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(test.begin(), test.end(), '/', '_');
    dir_ =
        fs::temp_directory_path() / ("yubi_conformance_" + std::to_string(getpid()) + "_" + test);
    fs::remove_all(dir_);
    reader_ = Write(dir_ / "video", true);
    no_video_ = Write(dir_ / "no_video", false);
  }
  ~PlaybackBackend() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::unique_ptr<Camera> Make() override {
    PlaybackOptions o;
    o.paced = false;
    o.loop = true;
    return std::make_unique<PlaybackCamera>(reader_, 0, o);
  }
  std::unique_ptr<Camera> MakeUnopenable() override {
    return std::make_unique<PlaybackCamera>(no_video_, 0, PlaybackOptions{});
  }

 private:
  static constexpr int kW = 32, kH = 24;
  static std::shared_ptr<RecordingReader> Write(const fs::path& dir, bool video) {
    SessionInfo info;
    info.fps = 100;
    info.cameras.resize(1);
    info.cameras[0].name = "rec0";
    info.cameras[0].width = kW;
    info.cameras[0].height = kH;
    info.source["kind"] = "test";
    RecordingWriterOptions opt;
    opt.video = video;
    opt.codec = VideoCodec::kRaw;
    opt.encoder_threads = 1;
    {
      RecordingWriter writer(dir.string(), info, opt);
      std::vector<uint8_t> image(kW * kH);
      for (int f = 0; f < 6; ++f) {
        std::fill(image.begin(), image.end(), static_cast<uint8_t>(10 * f));
        std::vector<RecordingWriter::CameraFrame> set(1);
        set[0].timestamp_ns = f * 10000000LL;
        if (video) set[0].image = image.data();
        set[0].stride = kW;
        writer.WriteFrameSet(f, set);
      }
      writer.Finish();
    }
    return std::make_shared<RecordingReader>(RecordingReader::Open(dir.string()));
  }
  fs::path dir_;
  std::shared_ptr<RecordingReader> reader_, no_video_;
};

INSTANTIATE_TEST_SUITE_P(
    Capture, CameraConformance,
    ::testing::Values(
        ConformanceCase{"scripted", [] { return std::make_unique<ScriptedBackend>(); }},
        ConformanceCase{"playback", [] { return std::make_unique<PlaybackBackend>(); }}),
    ConformanceCaseName);

}  // namespace
}  // namespace yubi
