#pragma once

// GigE Vision and USB3 Vision cameras through Aravis 0.8 (Aravis itself stays inside the .cc).
//
// Which device an id opens — and why nothing here ever broadcasts:
//   "192.168.10.21", "127.0.0.1"  a dotted IPv4 literal: a GigE Vision camera, opened by address.
//                                 The host side is the local address the kernel routes to the
//                                 camera (a UDP connect(), which sends nothing), then
//                                 arv_gv_device_new(host, camera): every GVCP packet is unicast to
//                                 that one address. No discovery, no DNS.
//   "Fake", "Fake_1", "Fake:SN"   Aravis' in-library simulated camera (arv_fake_device_new; no
//                                 network at all). "Fake" and "Fake_1" get serial "1".
//   anything else                 a USB3 Vision device id (Aravis' "<vendor>-<serial>" or
//                                 "<vendor>-<guid>-<serial>"), looked up on the USB3 Vision
//                                 interface only (a local libusb enumeration).
// We never call arv_open_device(), arv_camera_new(id), arv_update_device_list() or
// arv_get_n_devices(): in Aravis 0.8.26 the GigE interface answers an id it does not know (a
// serial, a model, a typo, NULL) by broadcasting a discovery packet on every interface, and
// resolves a hostname through DNS first. Given an IPv4 literal arv_open_device() happens to stay
// unicast (arv_gv_interface_camera_locate picks the interface on the camera's subnet, or sends a
// unicast READREG from each interface), but that is an implementation detail one typo away from
// a broadcast, so we do not rely on it. To list USB3 Vision ids without touching the network, run
// `unshare -n arv-tool-0.8` (USB is still visible inside an empty network namespace).
//
// Loss and return: Aravis' GigE heartbeat thread reads the control-channel privilege register
// every second; when the camera stops answering it retries for 5 s and then emits the device's
// "control-lost" signal (about 6 s after the death, measured with 0.8.26), on which the camera
// turns lost: Grab() returns kLost. Reopen() then opens the same id again and reapplies the last
// settings; while the camera is away it fails after one GVCP timeout (2.5 s: 5 tries of 500 ms).
// A lost device is released without further commands, and Aravis' own teardown of it (its
// stream and device finalizers wait out GVCP timeouts, ~5 s) runs on a detached helper thread,
// so Close() and Reopen() are not held up by it. A camera that died but is not yet known lost
// costs Close() those timeouts (AcquisitionStop, then the teardown).

// Testing without hardware (see aravis_camera_test.cpp):
//   - In-process GigE simulator over real GVCP/GVSP on loopback:
//     arv_gv_fake_camera_new("127.0.0.1", "GV01"), opened here by the id "127.0.0.1". Its images
//     come from arv_fake_camera_set_fill_pattern() on arv_gv_fake_camera_get_fake_camera();
//     inside the callback the buffer's width, height and frame id are known
//     (arv_buffer_get_image_width ...) and arv_buffer_get_data() points at the pixels (its size
//     reads 0 there: only Aravis' own pattern sets the received size; over GVSP the receiver
//     counts the bytes, so it is right). Packet loss: g_object_set(fake, "gvsp-lost-ratio", 0.05,
//     NULL) (a fraction; arv-fake-gv-camera-0.8 -r takes packets per thousand). A lost packet
//     gives a buffer with status MISSING_PACKETS (its size still reads full), which Grab() counts
//     and drops. Death: g_object_unref() the simulator (or kill the arv-fake-gv-camera-0.8
//     process); a new one on the same address is a camera that came back.
//   - The in-library Fake device (id "Fake..."): SetFakeFill() draws its frames. Its buffers report
//     a received size of 0 with a custom pattern, which Grab() accepts for this device only. (Its
//     trigger mode fires by itself at 25 Hz; only the GigE simulator honours a software trigger.)
// Anything GigE, simulator included, belongs inside a private network namespace:
//   unshare -n sh -c 'ip link set lo up; exec PROGRAM'

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "capture/camera.h"

namespace yubi {

// Counters of the camera's stream since Configure (Aravis' own, plus ours).
struct AravisStreamStats {
  uint64_t completed = 0;        // buffers Aravis filled completely
  uint64_t failures = 0;         // buffers Aravis gave up on (missing packets, timeouts, ...)
  uint64_t underruns = 0;        // frames Aravis dropped for want of a free buffer
  uint64_t incomplete = 0;       // frames Grab() rejected (status not SUCCESS, short, bad size)
  uint64_t missing_packets = 0;  // GigE only: packets never received
  uint64_t resent_packets = 0;   // GigE only: packets recovered by a resend request
};

// One GigE Vision / USB3 Vision camera (see above for the id rules). Settings: Mono8 or Mono16
// (converted to Mono8 for the frame), region of interest (0 for the full sensor), exposure in µs,
// gain in the device's Gain unit (dB on SFNC cameras), frame rate, trigger (free run; software;
// hardware on settings.trigger_line), GigE packet size (kept within the link MTU; 0 leaves
// Aravis' negotiated size) and the pool of settings.buffer_count buffers.
//
// Frame ids: the device's frame counter, extended past the 16-bit wrap of GigE Vision block ids
// (…65534, 65535, 1, 2… becomes …65534, 65535, 65536, 65537…). A camera that comes back after a
// loss may start its counter again. Device timestamps are Aravis' in ns (kNoTimestamp for 0).
//
// Threads as for Camera: Grab() on the acquisition thread; stream_stats() may be called from any
// thread. Stop() on a lost camera leaves it lost (Reopen() is the way back).
class AravisCamera : public Camera {
 public:
  AravisCamera(std::string name, std::string id);
  ~AravisCamera() override;
  AravisCamera(const AravisCamera&) = delete;
  AravisCamera& operator=(const AravisCamera&) = delete;

  const std::string& id() const { return id_; }
  AravisStreamStats stream_stats() const;

  // Fake device only, while not streaming: draws each frame as Mono8 (pixels: width×height,
  // stride width; a Mono16 frame gets the values in its high byte) on Aravis' stream thread, given
  // the device's raw frame id; nullptr restores Aravis' diagonal ramp. For tests and demos.
  using FakeFill = std::function<void(uint64_t frame_id, int width, int height, uint8_t* pixels)>;
  Status SetFakeFill(FakeFill fill);

 protected:
  Status DoOpen() override;
  Status DoConfigure(const CameraSettings& settings) override;
  Status DoStart() override;
  GrabStatus DoGrab(int timeout_ms, Frame* frame) override;
  Status DoStop() override;
  void DoClose() override;
  // Drops the dead device without talking to it, opens the same id again and reapplies settings.
  Status DoReopen(const CameraSettings& settings) override;
  Status DoTrigger() override;

 private:
  struct Impl;
  std::string id_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace yubi
