#pragma once

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include "capture/camera.h"

namespace yubi {

// One thing a scripted camera's Grab does.
struct ScriptedStep {
  enum class Kind {
    kFrame,       // a frame with the step's id, timestamps, size and pixel value
    kTimeout,     // GrabStatus::kTimeout at once
    kIncomplete,  // GrabStatus::kIncomplete (a damaged frame)
    kLost,        // GrabStatus::kLost; Reopen then fails `reopen_failures` times
    kEnd,         // GrabStatus::kEnd (a finite source ran out)
  };
  Kind kind = Kind::kFrame;
  uint64_t frame_id = 0;
  int64_t device_timestamp_ns = kNoTimestamp;
  int64_t arrival_ns = 0;  // the frame's arrival, on the test's own clock
  int width = 0;           // 0: the configured size
  int height = 0;
  uint8_t fill = 0;  // every pixel of the frame
  int reopen_failures = 0;

  static ScriptedStep FrameAt(uint64_t id, int64_t arrival_ns, int64_t device_ns = kNoTimestamp,
                              uint8_t fill = 0);
  static ScriptedStep Sized(uint64_t id, int64_t arrival_ns, int width, int height);
  static ScriptedStep Timeout() { return {Kind::kTimeout}; }
  static ScriptedStep Incomplete() { return {Kind::kIncomplete}; }
  static ScriptedStep Lost(int reopen_failures);
  static ScriptedStep End() { return {Kind::kEnd}; }
};

// A camera that does what a script says, when the test says: Grab delivers the next step only once
// the test has released it (Release), so acquisition threads and frame sync can be tested without
// depending on wall-clock timing. While no step is released (or the script is used up) Grab waits
// up to its timeout and returns kTimeout, counted as an idle timeout apart from the scripted ones.
//
// Threads: Grab on the acquisition thread; Release, the Wait calls, Unplug/Replug and the
// counters from the test's thread at any time.
class ScriptedCamera : public Camera {
 public:
  // Configure accepts any size (0: width × height here) in Mono8 and delivers that.
  ScriptedCamera(std::string name, std::vector<ScriptedStep> steps, int width = 64,
                 int height = 48);
  ~ScriptedCamera() override;

  // Lets Grab deliver `n` more steps.
  void Release(size_t n = 1);
  // Lets Grab deliver every step.
  void ReleaseAll();
  // Waits until `n` steps have been delivered and Grab is waiting again, i.e. the caller of Grab
  // has handled all `n`; false after `guard_ms` (a stuck thread), never true early.
  bool WaitHandled(size_t n, int guard_ms = 20000);
  // Waits until Reopen has been attempted `n` times; false after `guard_ms`.
  bool WaitReopenAttempts(int n, int guard_ms = 20000);
  // The device goes away (the next Grab is kLost and Reopen fails) / comes back.
  void Unplug();
  void Replug();

  size_t delivered() const;
  int reopen_attempts() const;
  int triggers() const;
  uint64_t idle_timeouts() const;

 protected:
  Status DoOpen() override;
  Status DoConfigure(const CameraSettings& settings) override;
  Status DoStart() override;
  GrabStatus DoGrab(int timeout_ms, Frame* frame) override;
  Status DoStop() override;
  void DoClose() override;
  Status DoReopen(const CameraSettings& settings) override;
  Status DoTrigger() override;

 private:
  const std::vector<ScriptedStep> steps_;
  const int default_width_, default_height_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  size_t released_ = 0;
  size_t next_ = 0;       // steps delivered
  bool waiting_ = false;  // Grab is waiting for a step
  bool unplugged_ = false;
  int away_ = 0;  // Reopen failures still to come
  int reopen_attempts_ = 0;
  int triggers_ = 0;
  uint64_t idle_timeouts_ = 0;
  std::vector<uint8_t> pixels_;
};

}  // namespace yubi
