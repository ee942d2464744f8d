#include "capture/aravis/aravis_camera.h"

#include <arpa/inet.h>
#include <arv.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

namespace yubi {
namespace {

constexpr uint16_t kGvcpPort = 3956;
// GigE Vision block ids are 16 bits and skip 0: 65535 is followed by 1.
constexpr uint64_t kGvBlockIdPeriod = 65535;

// Returns the message of *error (or `fallback`) and frees it.
std::string TakeMessage(GError** error, const char* fallback = "unknown error") {
  std::string m = (error != nullptr && *error != nullptr && (*error)->message != nullptr)
                      ? (*error)->message
                      : fallback;
  if (error != nullptr) g_clear_error(error);
  return m;
}

bool ParseIpv4(const std::string& s, in_addr* out) {
  // inet_pton accepts only the full dotted quad ("10.1" and hostnames are refused), which keeps
  // anything that would need a resolver or a discovery out of the GigE path.
  return inet_pton(AF_INET, s.c_str(), out) == 1;
}

// "Fake", "Fake_1" → "1"; "Fake_7" / "Fake:GV7" → "7" / "GV7". False for any other id.
bool FakeSerial(const std::string& id, std::string* serial) {
  if (id == "Fake") {
    *serial = "1";
    return true;
  }
  if (id.size() > 5 && id.compare(0, 4, "Fake") == 0 && (id[4] == '_' || id[4] == ':')) {
    *serial = id.substr(5);
    return true;
  }
  return false;
}

// The local address the kernel would use to reach `device`: connect() on a UDP socket only picks
// the route, it sends nothing.
bool RouteSourceAddress(in_addr device, in_addr* source, std::string* why) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    *why = std::string("socket: ") + std::strerror(errno);
    return false;
  }
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(kGvcpPort);
  dst.sin_addr = device;
  bool ok = connect(fd, reinterpret_cast<const sockaddr*>(&dst), sizeof(dst)) == 0;
  if (!ok) *why = std::strerror(errno);
  sockaddr_in src{};
  socklen_t len = sizeof(src);
  if (ok && getsockname(fd, reinterpret_cast<sockaddr*>(&src), &len) != 0) {
    *why = std::string("getsockname: ") + std::strerror(errno);
    ok = false;
  }
  close(fd);
  if (ok) *source = src.sin_addr;
  return ok;
}

// MTU of the interface that holds `local` (0 if unknown).
int InterfaceMtu(in_addr local) {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return 0;
  std::string name;
  for (ifaddrs* i = list; i != nullptr; i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET) continue;
    if (reinterpret_cast<const sockaddr_in*>(i->ifa_addr)->sin_addr.s_addr == local.s_addr) {
      name = i->ifa_name;
      break;
    }
  }
  freeifaddrs(list);
  if (name.empty() || name.size() >= IFNAMSIZ) return 0;
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return 0;
  ifreq req{};
  std::memcpy(req.ifr_name, name.c_str(), name.size() + 1);
  const int mtu = ioctl(fd, SIOCGIFMTU, &req) == 0 ? req.ifr_mtu : 0;
  close(fd);
  return mtu;
}

// Rounds v down to a multiple of inc counted from lo (GenICam increments start at the minimum).
int RoundDown(int v, int lo, int inc) {
  if (inc <= 1 || v <= lo) return v;
  return lo + (v - lo) / inc * inc;
}

}  // namespace

struct AravisCamera::Impl {
  explicit Impl(std::string who_in) : who(std::move(who_in)) {}

  Status Error(const std::string& what) const { return Status::Error(who + ": " + what); }
  Status Error(const std::string& what, GError** e) const {
    return Status::Error(who + ": " + what + ": " + TakeMessage(e));
  }

  Status OpenDevice(const std::string& id);
  Status Apply(const CameraSettings& s, CameraSettings* actual);
  GrabStatus Take(ArvBuffer* buffer, Frame* frame);
  uint64_t ExtendFrameId(uint64_t raw);
  void InstallFakeFill();
  void DestroyStream();
  // Drops stream, camera and device. `stop_acquisition` sends AcquisitionStop first.
  // `unreachable`: the device is lost (or may be), so nothing is sent to it and Aravis' own
  // teardown, which can wait out GVCP timeouts, runs off this thread.
  void Release(bool stop_acquisition, bool unreachable);

  static void OnControlLost(ArvDevice*, gpointer self) {
    // Aravis' heartbeat thread: only the flag, Grab() acts on it.
    static_cast<Impl*>(self)->lost.store(true);
  }
  static void FakeFillTrampoline(ArvBuffer* buffer, void* self, guint32, guint32,
                                 ArvPixelFormat format);

  const std::string who;  // "name (id)", the start of every message

  ArvDevice* device = nullptr;
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;  // replaced only under stream_mu (stream_stats() reads it)
  mutable std::mutex stream_mu;
  gulong lost_handler = 0;
  std::atomic<bool> lost{false};
  // actual().trigger for Trigger(), which may run while a Reopen on the acquisition thread
  // rewrites actual_.
  std::atomic<TriggerMode> trigger{TriggerMode::kFreeRun};
  bool is_gv = false;
  bool is_fake = false;
  int link_mtu = 0;  // GigE: MTU of the host interface towards the camera (0: unknown)

  // The configured image, as the device sends it.
  ArvPixelFormat arv_format = 0;
  PixelFormat format = PixelFormat::kMono8;
  int width = 0;
  int height = 0;
  int bytes_per_pixel = 1;
  size_t payload = 0;
  int mono16_shift = 8;
  std::vector<uint8_t> mono8;  // the frame handed out, valid until the next Grab

  bool have_raw_id = false;
  uint64_t last_raw_id = 0;
  uint64_t id_offset = 0;
  std::atomic<uint64_t> incomplete{0};

  FakeFill fake_fill;                 // SetFakeFill's drawing, called on the fake stream thread
  std::vector<uint8_t> fill_scratch;  // Mono8 drawing for a Mono16 fake (that thread only)
};

void AravisCamera::Impl::FakeFillTrampoline(ArvBuffer* buffer, void* self, guint32, guint32,
                                            ArvPixelFormat format) {
  Impl* m = static_cast<Impl*>(self);
  if (!m->fake_fill || buffer == nullptr) return;
  size_t size = 0;
  // Aravis hands the pattern callback a buffer to fill; the accessor is const only by habit.
  auto* pixels = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
  const int w = arv_buffer_get_image_width(buffer);
  const int h = arv_buffer_get_image_height(buffer);
  if (pixels == nullptr || w <= 0 || h <= 0) return;
  const uint64_t id = arv_buffer_get_frame_id(buffer);
  if (format == ARV_PIXEL_FORMAT_MONO_8) {
    m->fake_fill(id, w, h, pixels);
  } else if (format == ARV_PIXEL_FORMAT_MONO_16) {
    // The drawing is Mono8; a Mono16 frame carries it in the high byte (little endian).
    const size_t n = static_cast<size_t>(w) * h;
    m->fill_scratch.resize(n);
    m->fake_fill(id, w, h, m->fill_scratch.data());
    for (size_t i = 0; i < n; ++i) {
      pixels[2 * i] = 0;
      pixels[2 * i + 1] = m->fill_scratch[i];
    }
  }
}

void AravisCamera::Impl::InstallFakeFill() {
  if (!is_fake || device == nullptr) return;
  ArvFakeCamera* fake = arv_fake_device_get_fake_camera(ARV_FAKE_DEVICE(device));
  if (fake == nullptr) return;
  if (fake_fill) {
    arv_fake_camera_set_fill_pattern(fake, &Impl::FakeFillTrampoline, this);
  } else {
    arv_fake_camera_set_fill_pattern(fake, nullptr, nullptr);  // Aravis' diagonal ramp
  }
}

Status AravisCamera::Impl::OpenDevice(const std::string& id) {
  GError* e = nullptr;
  ArvDevice* dev = nullptr;
  in_addr ip{};
  std::string serial;
  is_gv = false;
  is_fake = false;
  link_mtu = 0;
  if (ParseIpv4(id, &ip)) {
    in_addr local{};
    std::string why;
    if (!RouteSourceAddress(ip, &local, &why)) return Error("no route to the camera: " + why);
    GInetAddress* host = g_inet_address_new_from_bytes(
        reinterpret_cast<const guint8*>(&local.s_addr), G_SOCKET_FAMILY_IPV4);
    GInetAddress* cam = g_inet_address_new_from_bytes(reinterpret_cast<const guint8*>(&ip.s_addr),
                                                      G_SOCKET_FAMILY_IPV4);
    dev = arv_gv_device_new(host, cam, &e);
    g_object_unref(host);
    g_object_unref(cam);
    is_gv = true;
    link_mtu = InterfaceMtu(local);
  } else if (FakeSerial(id, &serial)) {
    // Aravis' fake camera refuses (with a critical warning) serials of 16 characters or more.
    if (serial.empty() || serial.size() >= 16) return Error("fake serial must be 1-15 characters");
    dev = arv_fake_device_new(serial.c_str(), &e);
    is_fake = true;
  } else {
    // USB3 Vision only: the GigE interface would broadcast a discovery for an unknown id.
    ArvInterface* usb = arv_uv_interface_get_instance();
    if (usb == nullptr) return Error("this Aravis has no USB3 Vision support");
    dev = arv_interface_open_device(usb, id.c_str(), &e);
    if (dev == nullptr && e == nullptr) {
      return Error("no USB3 Vision device with this id (GigE cameras are opened by IPv4 address)");
    }
  }
  if (dev == nullptr || e != nullptr) {
    if (dev != nullptr) g_object_unref(dev);
    return Error(is_gv ? "cannot open GigE Vision camera" : "cannot open device", &e);
  }
  device = dev;
  lost_handler = g_signal_connect(device, "control-lost", G_CALLBACK(&Impl::OnControlLost), this);
  camera = arv_camera_new_with_device(device, &e);
  if (camera == nullptr || e != nullptr) return Error("cannot use the device as a camera", &e);
  InstallFakeFill();
  return Status::Ok();
}

void AravisCamera::Impl::DestroyStream() {
  ArvStream* old = nullptr;
  {
    std::lock_guard<std::mutex> lock(stream_mu);
    old = stream;
    stream = nullptr;
  }
  // Joins Aravis' receiving thread and frees the pool, outside the lock.
  if (old != nullptr) g_object_unref(old);
}

void AravisCamera::Impl::Release(bool stop_acquisition, bool unreachable) {
  if (camera != nullptr && stop_acquisition && !unreachable) {
    GError* e = nullptr;
    arv_camera_stop_acquisition(camera, &e);
    g_clear_error(&e);
  }
  if (device != nullptr && lost_handler != 0) g_signal_handler_disconnect(device, lost_handler);
  lost_handler = 0;
  ArvStream* st = nullptr;
  {
    std::lock_guard<std::mutex> lock(stream_mu);
    st = stream;
    stream = nullptr;
  }
  ArvCamera* cam = camera;
  ArvDevice* dev = device;
  camera = nullptr;
  device = nullptr;
  // The last references: Aravis joins its stream and heartbeat threads and gives up control.
  auto unref = [st, cam, dev] {
    if (st != nullptr) g_object_unref(st);
    if (cam != nullptr) g_object_unref(cam);
    if (dev != nullptr) g_object_unref(dev);
  };
  if (unreachable && is_gv) {
    // With the camera gone, Aravis 0.8.26's GigE stream and device finalizers each wait out a
    // GVCP command's retries (about 2.5 s apiece). Nothing of ours is referenced any more (the
    // signal is disconnected), so a helper thread sits that out and Reopen/Close stay quick.
    std::thread(unref).detach();
  } else {
    unref();
  }
}

Status AravisCamera::Impl::Apply(const CameraSettings& s, CameraSettings* actual) {
  DestroyStream();
  GError* e = nullptr;
  ArvPixelFormat want;
  switch (s.format) {
    case PixelFormat::kMono8:
      want = ARV_PIXEL_FORMAT_MONO_8;
      break;
    case PixelFormat::kMono16:
      want = ARV_PIXEL_FORMAT_MONO_16;
      break;
    default:
      return Error(std::string("pixel format ") + PixelFormatName(s.format) +
                   " is not offered by the Aravis backend (Mono8, Mono16)");
  }
  if (s.buffer_count < 1) return Error("buffer_count must be at least 1");
  if (s.width < 0 || s.height < 0 || s.offset_x < 0 || s.offset_y < 0) {
    return Error("negative region of interest");
  }

  arv_camera_set_acquisition_mode(camera, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
  if (e != nullptr) return Error("AcquisitionMode=Continuous", &e);
  // The format first: it bounds the region on some sensors.
  arv_camera_set_pixel_format(camera, want, &e);
  if (e != nullptr) return Error(std::string("PixelFormat=") + PixelFormatName(s.format), &e);

  // Region: offsets to 0 first so the bounds are the full sensor's, then 0 = "all that is left".
  arv_camera_set_region(camera, 0, 0, 0, 0, &e);
  if (e != nullptr) return Error("resetting the region offsets", &e);
  int w_min = 1, w_max = 0, h_min = 1, h_max = 0;
  arv_camera_get_width_bounds(camera, &w_min, &w_max, &e);
  if (e == nullptr) arv_camera_get_height_bounds(camera, &h_min, &h_max, &e);
  if (e != nullptr) return Error("reading the region bounds", &e);
  int w = s.width > 0 ? s.width : w_max - s.offset_x;
  int h = s.height > 0 ? s.height : h_max - s.offset_y;
  if (w < w_min || h < h_min || s.offset_x + w > w_max || s.offset_y + h > h_max) {
    return Error("region " + std::to_string(w) + "x" + std::to_string(h) + "+" +
                 std::to_string(s.offset_x) + "+" + std::to_string(s.offset_y) +
                 " does not fit the sensor (" + std::to_string(w_max) + "x" +
                 std::to_string(h_max) + ")");
  }
  // Devices refuse values off their increments; take the nearest smaller that fits.
  const int w_inc = arv_camera_get_width_increment(camera, nullptr);
  const int h_inc = arv_camera_get_height_increment(camera, nullptr);
  w = RoundDown(w, w_min, w_inc);
  h = RoundDown(h, h_min, h_inc);
  int ox = s.offset_x, oy = s.offset_y;
  if (ox > 0 || oy > 0) {
    ox = RoundDown(ox, 0, arv_camera_get_x_offset_increment(camera, nullptr));
    oy = RoundDown(oy, 0, arv_camera_get_y_offset_increment(camera, nullptr));
  }
  arv_camera_set_region(camera, ox, oy, w, h, &e);
  if (e != nullptr) return Error("setting the region", &e);

  // The rate before the trigger: Aravis' frame-rate setter turns the frame-start trigger off on
  // some cameras.
  if (s.fps > 0) {
    if (!arv_camera_is_frame_rate_available(camera, nullptr)) {
      return Error("the device has no settable frame rate");
    }
    arv_camera_set_frame_rate(camera, s.fps, &e);
    if (e != nullptr) return Error("AcquisitionFrameRate=" + std::to_string(s.fps), &e);
  }
  switch (s.trigger) {
    case TriggerMode::kFreeRun:
      arv_camera_clear_triggers(camera, &e);
      // A camera without trigger features is free running already.
      if (e != nullptr &&
          !g_error_matches(e, ARV_DEVICE_ERROR, ARV_DEVICE_ERROR_FEATURE_NOT_FOUND) &&
          !g_error_matches(e, ARV_GC_ERROR, ARV_GC_ERROR_PROPERTY_NOT_DEFINED)) {
        return Error("TriggerMode=Off", &e);
      }
      g_clear_error(&e);
      break;
    case TriggerMode::kSoftware:
      arv_camera_set_trigger(camera, "Software", &e);
      if (e != nullptr) return Error("TriggerSource=Software", &e);
      break;
    case TriggerMode::kHardware:
      arv_camera_set_trigger(camera, s.trigger_line.c_str(), &e);
      if (e != nullptr) return Error("TriggerSource=" + s.trigger_line, &e);
      break;
  }
  if (s.exposure_us > 0) {
    if (arv_camera_is_exposure_auto_available(camera, nullptr)) {
      arv_camera_set_exposure_time_auto(camera, ARV_AUTO_OFF, nullptr);
    }
    arv_camera_set_exposure_time(camera, s.exposure_us, &e);
    if (e != nullptr) return Error("ExposureTime=" + std::to_string(s.exposure_us) + " us", &e);
  }
  if (s.gain_db >= 0) {
    if (arv_camera_is_gain_auto_available(camera, nullptr)) {
      arv_camera_set_gain_auto(camera, ARV_AUTO_OFF, nullptr);
    }
    arv_camera_set_gain(camera, s.gain_db, &e);
    if (e != nullptr) return Error("Gain=" + std::to_string(s.gain_db), &e);
  }

  int packet_size = 0;
  if (is_gv) {
    // A stream packet larger than the link MTU never arrives whole; keep within it (and within
    // the 16-bit GevSCPSPacketSize field, which a larger value wraps).
    int want_packet = std::min(s.packet_size, 65535);
    if (want_packet <= 0) {
      const int current = static_cast<int>(arv_camera_gv_get_packet_size(camera, nullptr));
      if (link_mtu > 0 && current > link_mtu) want_packet = link_mtu;
    } else if (link_mtu > 0) {
      want_packet = std::min(want_packet, link_mtu);
    }
    if (want_packet > 0) {
      // Ours, as asked: Aravis would otherwise re-negotiate it when the stream is created.
      arv_camera_gv_set_packet_size_adjustment(camera, ARV_GV_PACKET_SIZE_ADJUSTMENT_NEVER);
      arv_camera_gv_set_packet_size(camera, want_packet, &e);
      if (e != nullptr) return Error("GevSCPSPacketSize=" + std::to_string(want_packet), &e);
    }
  }

  // What the device made of it all.
  int gx = 0, gy = 0, gw = 0, gh = 0;
  arv_camera_get_region(camera, &gx, &gy, &gw, &gh, &e);
  if (e != nullptr) return Error("reading the region back", &e);
  const ArvPixelFormat got = arv_camera_get_pixel_format(camera, &e);
  if (e != nullptr) return Error("reading the pixel format back", &e);
  if (got == ARV_PIXEL_FORMAT_MONO_8) {
    format = PixelFormat::kMono8;
  } else if (got == ARV_PIXEL_FORMAT_MONO_16) {
    format = PixelFormat::kMono16;
  } else {
    char hex[16];
    std::snprintf(hex, sizeof(hex), "0x%08x", static_cast<unsigned>(got));
    return Error(std::string("device delivers pixel format ") + hex + ", not Mono8 or Mono16");
  }
  const guint payload_bytes = arv_camera_get_payload(camera, &e);
  if (e != nullptr) return Error("reading the payload size", &e);
  const size_t image_bytes = static_cast<size_t>(gw) * gh * ARV_PIXEL_FORMAT_BIT_PER_PIXEL(got) / 8;
  if (gw <= 0 || gh <= 0 || payload_bytes < image_bytes) {
    return Error("payload of " + std::to_string(payload_bytes) + " bytes for a " +
                 std::to_string(gw) + "x" + std::to_string(gh) + " image");
  }

  ArvStream* st = arv_camera_create_stream(camera, nullptr, nullptr, &e);
  if (st == nullptr || e != nullptr) {
    if (st != nullptr) g_object_unref(st);
    return Error("cannot create the stream", &e);
  }
  // The fixed pool: Aravis fills these and we hand each back as soon as it is converted.
  for (int i = 0; i < s.buffer_count; ++i) {
    arv_stream_push_buffer(st, arv_buffer_new_allocate(payload_bytes));
  }
  if (is_gv) packet_size = static_cast<int>(arv_camera_gv_get_packet_size(camera, nullptr));
  {
    std::lock_guard<std::mutex> lock(stream_mu);
    stream = st;
  }

  arv_format = got;
  width = gw;
  height = gh;
  bytes_per_pixel = static_cast<int>(ARV_PIXEL_FORMAT_BIT_PER_PIXEL(got) / 8);
  payload = payload_bytes;
  mono16_shift = s.mono16_shift;
  mono8.assign(static_cast<size_t>(gw) * gh, 0);
  incomplete = 0;

  *actual = s;
  actual->width = gw;
  actual->height = gh;
  actual->offset_x = gx;
  actual->offset_y = gy;
  actual->format = format;
  actual->packet_size = packet_size;
  if (arv_camera_is_frame_rate_available(camera, nullptr)) {
    const double fps = arv_camera_get_frame_rate(camera, &e);
    if (e == nullptr) actual->fps = fps;
    g_clear_error(&e);
  }
  if (arv_camera_is_exposure_time_available(camera, nullptr)) {
    const double us = arv_camera_get_exposure_time(camera, &e);
    if (e == nullptr) actual->exposure_us = us;
    g_clear_error(&e);
  }
  if (arv_camera_is_gain_available(camera, nullptr)) {
    const double gain = arv_camera_get_gain(camera, &e);
    if (e == nullptr) actual->gain_db = gain;
    g_clear_error(&e);
  }
  return Status::Ok();
}

uint64_t AravisCamera::Impl::ExtendFrameId(uint64_t raw) {
  // A step back by more than half the 16-bit range from the top of it is the block-id wrap;
  // anything else (64-bit ids, a restarted camera) passes through as it is.
  if (have_raw_id && raw < last_raw_id && last_raw_id <= kGvBlockIdPeriod &&
      last_raw_id - raw > kGvBlockIdPeriod / 2) {
    id_offset += kGvBlockIdPeriod;
  }
  have_raw_id = true;
  last_raw_id = raw;
  return raw + id_offset;
}

GrabStatus AravisCamera::Impl::Take(ArvBuffer* buffer, Frame* frame) {
  const ArvBufferStatus status = arv_buffer_get_status(buffer);
  if (status != ARV_BUFFER_STATUS_SUCCESS) {
    ++incomplete;
    return GrabStatus::kIncomplete;
  }
  size_t size = 0;
  const auto* data = static_cast<const uint8_t*>(arv_buffer_get_data(buffer, &size));
  // Aravis' fake camera fills the buffer in place and only its own pattern records the received
  // size: with ours the buffer is whole but says 0.
  if (is_fake && size == 0 && fake_fill) size = payload;
  const int w = arv_buffer_get_image_width(buffer);
  const int h = arv_buffer_get_image_height(buffer);
  int x_padding = 0, y_padding = 0;
  arv_buffer_get_image_padding(buffer, &x_padding, &y_padding);
  const int stride = w * bytes_per_pixel + std::max(0, x_padding);
  const size_t needed =
      h > 0 ? static_cast<size_t>(stride) * (h - 1) + static_cast<size_t>(w) * bytes_per_pixel : 0;
  // A buffer Aravis calls complete can still be short (a device that ends the frame early, a
  // packet size beyond the link's): count it, never hand out the garbage.
  if (data == nullptr || w != width || h != height || size < needed ||
      arv_buffer_get_image_pixel_format(buffer) != arv_format) {
    ++incomplete;
    return GrabStatus::kIncomplete;
  }
  if (!ConvertToMono8(format, data, size, w, h, stride, mono16_shift, mono8.data())) {
    ++incomplete;
    return GrabStatus::kIncomplete;
  }
  frame->frame_id = ExtendFrameId(arv_buffer_get_frame_id(buffer));
  const guint64 ts = arv_buffer_get_timestamp(buffer);
  frame->device_timestamp_ns = ts != 0 ? static_cast<int64_t>(ts) : kNoTimestamp;
  frame->width = w;
  frame->height = h;
  frame->stride = w;
  frame->pixels = mono8.data();
  return GrabStatus::kFrame;
}

AravisCamera::AravisCamera(std::string name, std::string id)
    : Camera(std::move(name)), id_(std::move(id)) {
  impl_ = std::make_unique<Impl>(name_ + " (" + id_ + ")");
}

AravisCamera::~AravisCamera() { Close(); }

Status AravisCamera::DoOpen() {
  impl_->lost = false;
  Status s = impl_->OpenDevice(id_);
  if (!s) impl_->Release(false, false);
  return s;
}

Status AravisCamera::DoConfigure(const CameraSettings& settings) {
  if (impl_->lost) {
    MarkLost();
    return impl_->Error("lost (control of the device is gone)");
  }
  CameraSettings actual;
  Status s = impl_->Apply(settings, &actual);
  if (!s) return s;  // the device is open, but without a pool
  actual_ = actual;
  impl_->trigger = actual.trigger;
  return Status::Ok();
}

Status AravisCamera::DoStart() {
  if (impl_->lost) {
    MarkLost();
    return impl_->Error("lost (control of the device is gone)");
  }
  GError* e = nullptr;
  arv_camera_start_acquisition(impl_->camera, &e);
  if (e != nullptr) return impl_->Error("AcquisitionStart", &e);
  return Status::Ok();
}

GrabStatus AravisCamera::DoGrab(int timeout_ms, Frame* frame) {
  Impl& m = *impl_;
  if (m.lost) return GrabStatus::kLost;
  // The stream pointer changes only on this thread (Configure/Reopen/Close), so no lock here.
  ArvBuffer* buffer = arv_stream_timeout_pop_buffer(
      m.stream, static_cast<guint64>(std::max(0, timeout_ms)) * 1000u);
  if (buffer == nullptr) return m.lost ? GrabStatus::kLost : GrabStatus::kTimeout;
  const int64_t arrival = MonotonicNs();
  const GrabStatus g = m.Take(buffer, frame);
  // Back into the pool at once: the pixels handed out live in our own Mono8 buffer.
  arv_stream_push_buffer(m.stream, buffer);
  if (g == GrabStatus::kFrame) {
    frame->camera = index_;
    frame->arrival_ns = arrival;
  }
  return g;
}

Status AravisCamera::DoStop() {
  if (impl_->lost) {
    MarkLost();  // nothing to stop; Reopen brings it back
    return Status::Ok();
  }
  GError* e = nullptr;
  arv_camera_stop_acquisition(impl_->camera, &e);
  if (e != nullptr) return impl_->Error("AcquisitionStop", &e);
  return Status::Ok();
}

void AravisCamera::DoClose() {
  const bool lost = state() == CameraState::kLost || impl_->lost;
  impl_->Release(state() == CameraState::kStreaming, lost);
}

Status AravisCamera::DoReopen(const CameraSettings& settings) {
  // The old device is gone for good: drop it without talking to it.
  impl_->Release(false, true);
  impl_->lost = false;
  Status s = impl_->OpenDevice(id_);
  CameraSettings actual;
  if (s) s = impl_->Apply(settings, &actual);
  if (!s) {
    impl_->Release(false, true);  // it may have gone again half-way
    return s;                     // still lost
  }
  actual_ = actual;
  impl_->trigger = actual.trigger;
  return Status::Ok();
}

Status AravisCamera::DoTrigger() {
  if (impl_->trigger != TriggerMode::kSoftware) {
    return impl_->Error("Trigger needs the software trigger mode");
  }
  GError* e = nullptr;
  arv_camera_software_trigger(impl_->camera, &e);
  if (e != nullptr) return impl_->Error("TriggerSoftware", &e);
  return Status::Ok();
}

AravisStreamStats AravisCamera::stream_stats() const {
  AravisStreamStats out;
  out.incomplete = impl_->incomplete.load();
  std::lock_guard<std::mutex> lock(impl_->stream_mu);
  ArvStream* st = impl_->stream;
  if (st == nullptr) return out;
  guint64 completed = 0, failures = 0, underruns = 0;
  arv_stream_get_statistics(st, &completed, &failures, &underruns);
  out.completed = completed;
  out.failures = failures;
  out.underruns = underruns;
  if (ARV_IS_GV_STREAM(st)) {
    out.missing_packets = arv_stream_get_info_uint64_by_name(st, "n_missing_packets");
    out.resent_packets = arv_stream_get_info_uint64_by_name(st, "n_resent_packets");
  }
  return out;
}

Status AravisCamera::SetFakeFill(FakeFill fill) {
  std::string serial;
  if (!FakeSerial(id_, &serial)) return impl_->Error("SetFakeFill needs a Fake device");
  if (state() == CameraState::kStreaming) return impl_->Error("SetFakeFill while streaming");
  Impl& m = *impl_;
  // Aravis' default pattern first: its pattern lock then guarantees no call of the old function
  // is running while we replace it.
  const bool installed = m.is_fake && m.device != nullptr;
  if (installed) {
    arv_fake_camera_set_fill_pattern(arv_fake_device_get_fake_camera(ARV_FAKE_DEVICE(m.device)),
                                     nullptr, nullptr);
  }
  m.fake_fill = std::move(fill);
  m.InstallFakeFill();
  return Status::Ok();
}

}  // namespace yubi
