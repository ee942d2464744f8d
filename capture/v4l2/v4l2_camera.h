#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "capture/camera.h"
#include "capture/v4l2/v4l2_device.h"

namespace yubi {

// A V4L2 video-capture device (UVC webcams, CSI sensors, vivid), streamed through memory-mapped
// buffers. libv4l2 stays in v4l2_device.cc; this class only sees the V4l2Io seam.
//
// Open      opens the node (O_RDWR | O_NONBLOCK) and checks it captures video and can stream.
// Configure negotiates the pixel format and size (VIDIOC_S_FMT: the driver may answer with another
//           size or format — a supported one is taken and shown in actual(), any other is refused),
//           the frame rate (VIDIOC_S_PARM, read back), exposure (V4L2_CID_EXPOSURE_ABSOLUTE, units
//           of 100 µs) and gain (V4L2_CID_GAIN) where the device has them — a missing control is a
//           note, not an error — then allocates and maps the fixed pool of `buffer_count` buffers
//           and the Mono8 conversion buffer. Nothing is allocated per frame after this.
// Start     queues every buffer and turns the stream on; Grab hands out one converted frame at a
//           time and gives the previous buffer back to the driver on the next Grab.
//
// What V4L2 cannot do, and how it is reported:
//  - region-of-interest offsets, packet size: ignored, with a note;
//  - software / hardware trigger: refused by Configure (free-running only), since a rig that counts
//    on a trigger for synchronisation must not run silently unsynchronised;
//  - gain: V4L2 gives V4L2_CID_GAIN no unit, so `gain_db` is written as the control's raw value
//    (clamped to its range) and actual().gain_db reports the raw value read back (-1: no control).
// actual().fps is 0 when the driver does not report a frame interval; actual().exposure_us is 0
// when the device has no absolute exposure control.
//
// Frames: frame_id is the driver's buffer sequence number (it counts dropped frames too, so gaps
// show drops; it restarts at 0 on every Start). device_timestamp_ns is the buffer timestamp when
// the driver stamps it with CLOCK_MONOTONIC (V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC) — the same clock as
// arrival_ns — and kNoTimestamp otherwise.
//
// Unplugging: ENODEV, ENXIO or EIO from the device (or any other failure to keep streaming) puts
// the camera in kLost; Grab then returns GrabStatus::kLost. Reopen() opens the same path again —
// use a stable path such as /dev/v4l/by-id/... since a replugged camera may get another
// /dev/videoN.
//
// Thread context: as for Camera. No call may run concurrently with another on the same camera:
// Grab() (and Reopen()/Start() after a loss) run on the acquisition thread; Stop() and Close() run
// once that thread has been joined. Cameras on different threads share nothing but the V4l2Io.
class V4l2Camera : public Camera {
 public:
  // `device_path`: e.g. "/dev/video0". `io`: the system calls (a fake in tests).
  V4l2Camera(std::string name, std::string device_path,
             std::shared_ptr<V4l2Io> io = SystemV4l2Io());
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  const std::string& device_path() const { return device_path_; }
  // What the last Configure could not do as asked (skipped controls, a changed format or rate).
  const std::vector<std::string>& notes() const { return notes_; }
  // Frames the driver flagged as damaged, delivered short, or that did not convert (since
  // construction; Reopen keeps counting).
  uint64_t incomplete_frames() const { return incomplete_frames_; }
  // Why the camera was lost (or the last Grab failure), naming the camera and path; empty if none.
  const std::string& last_error() const { return last_error_; }

 protected:
  Status DoOpen() override;
  Status DoConfigure(const CameraSettings& settings) override;
  Status DoStart() override;
  // Waits up to timeout_ms (negative: without limit) for a frame. The frame's pixels live in this
  // camera's conversion buffer and stay valid until the next Grab(), Stop() or Close().
  GrabStatus DoGrab(int timeout_ms, Frame* frame) override;
  Status DoStop() override;
  void DoClose() override;
  // Closes the dead descriptor and opens and configures the same path again.
  Status DoReopen(const CameraSettings& settings) override;

 private:
  struct MappedBuffer {
    void* start = nullptr;
    size_t length = 0;
  };

  // "name (path): what: strerror".
  std::string Describe(const std::string& what, int err) const;
  // Builds the error for a failed call and marks the camera lost when `err` says the device is
  // gone.
  Status Fail(const std::string& what, int err);
  // Same, for Grab: records last_error_ and returns GrabStatus::kLost (the camera is then lost).
  GrabStatus LoseStream(const std::string& what, int err);
  // ioctl, retried on EINTR. Returns 0 or the errno of the failure.
  int Xioctl(unsigned long request, void* arg);

  Status NegotiateFormat(const CameraSettings& s);
  Status NegotiateFrameRate(const CameraSettings& s);
  Status SetControls(const CameraSettings& s);
  // If `want`, sets control `id` to `value` (clamped to its range and step), first switching the
  // automatic control `auto_id` (0: none) to `manual_value`; then reads it back into *actual.
  // *present: the device has the control. What cannot be done becomes a note; only a vanished
  // device fails.
  Status SetControl(uint32_t id, const char* label, uint32_t auto_id, int32_t manual_value,
                    bool want, int64_t value, bool* present, int64_t* actual);
  Status AllocateBuffers(int count);
  // Unmaps the pool and, if `release_driver`, gives the driver's buffers back (REQBUFS 0).
  void ReleaseBuffers(bool release_driver);
  int QueueBuffer(uint32_t index);  // 0 or errno
  // Releases everything and closes the descriptor; state is left to the caller.
  void CloseDevice();

  std::string device_path_;
  std::shared_ptr<V4l2Io> io_;
  int fd_ = -1;

  std::vector<MappedBuffer> buffers_;  // the fixed pool, mapped at Configure
  bool driver_has_buffers_ = false;    // REQBUFS granted buffers that REQBUFS 0 must give back
  std::vector<uint8_t> mono8_;         // the conversion target, width × height
  uint32_t fourcc_ = 0;                // negotiated V4L2 pixel format
  int stride_ = 0;                     // bytes per row of the device's buffers
  size_t min_frame_bytes_ = 0;         // a frame shorter than this is incomplete
  int held_buffer_ = -1;               // dequeued and backing the last frame; requeued next Grab

  std::vector<std::string> notes_;
  std::string last_error_;
  uint64_t incomplete_frames_ = 0;
};

}  // namespace yubi
