#include "server/node_wire.h"

#include <msgpack.h>

#include <cmath>
#include <limits>
#include <memory>

namespace yubi {
namespace {

// yubi.node/1, as MessagePack arrays (docs/protocol.md, camera nodes):
//   frame:  [1, "frame", node, seq, sent_clock_ns, node_latency_ns, frame,
//            [[camera, frame_id, device_timestamp_ns, grab_clock_ns,
//              [[x, y, area, peak, roundness, flags], ...]], ...]]
//   status: [1, "status", node, frames_sent, sent_clock_ns,
//            [[camera, state, frames, dropped, incomplete, timeouts, lost, fps, error], ...]]
constexpr size_t kMaxCameras = 1024;
constexpr size_t kMaxBlobs = 100000;
constexpr size_t kMaxName = 256;

class Packer {
 public:
  Packer() {
    msgpack_sbuffer_init(&buf_);
    msgpack_packer_init(&pk_, &buf_, msgpack_sbuffer_write);
  }
  ~Packer() { msgpack_sbuffer_destroy(&buf_); }
  Packer(const Packer&) = delete;
  Packer& operator=(const Packer&) = delete;

  void Array(size_t n) { msgpack_pack_array(&pk_, n); }
  void Int(int64_t v) { msgpack_pack_int64(&pk_, v); }
  void Uint(uint64_t v) { msgpack_pack_uint64(&pk_, v); }
  void Float(float v) { msgpack_pack_float(&pk_, v); }
  void Double(double v) { msgpack_pack_double(&pk_, v); }
  void Str(const std::string& s) {
    msgpack_pack_str(&pk_, s.size());
    msgpack_pack_str_body(&pk_, s.data(), s.size());
  }
  std::string Take() const { return std::string(buf_.data, buf_.size); }

 private:
  msgpack_sbuffer buf_;
  msgpack_packer pk_;
};

// Reading: every accessor checks the type and names the field it reads in the error.
struct Reader {
  std::string* error;
  bool Fail(const std::string& where, const std::string& what) {
    *error = where + ": " + what;
    return false;
  }
  bool Array(const msgpack_object& o, const std::string& where, size_t min, size_t max,
             const msgpack_object** items, size_t* n) {
    if (o.type != MSGPACK_OBJECT_ARRAY) return Fail(where, "expected an array");
    if (o.via.array.size < min || o.via.array.size > max)
      return Fail(where, "expected " +
                             (min == max ? std::to_string(min)
                                         : std::to_string(min) + "-" + std::to_string(max)) +
                             " elements, got " + std::to_string(o.via.array.size));
    *items = o.via.array.ptr;
    *n = o.via.array.size;
    return true;
  }
  bool Int(const msgpack_object& o, const std::string& where, int64_t* v) {
    if (o.type == MSGPACK_OBJECT_POSITIVE_INTEGER) {
      if (o.via.u64 > static_cast<uint64_t>(INT64_MAX)) return Fail(where, "integer out of range");
      *v = static_cast<int64_t>(o.via.u64);
      return true;
    }
    if (o.type == MSGPACK_OBJECT_NEGATIVE_INTEGER) {
      *v = o.via.i64;
      return true;
    }
    return Fail(where, "expected an integer");
  }
  bool Uint(const msgpack_object& o, const std::string& where, uint64_t* v) {
    if (o.type != MSGPACK_OBJECT_POSITIVE_INTEGER)
      return Fail(where, "expected an unsigned integer");
    *v = o.via.u64;
    return true;
  }
  bool Number(const msgpack_object& o, const std::string& where, double* v) {
    if (o.type == MSGPACK_OBJECT_FLOAT32 || o.type == MSGPACK_OBJECT_FLOAT64) {
      *v = o.via.f64;
    } else if (o.type == MSGPACK_OBJECT_POSITIVE_INTEGER) {
      *v = static_cast<double>(o.via.u64);
    } else if (o.type == MSGPACK_OBJECT_NEGATIVE_INTEGER) {
      *v = static_cast<double>(o.via.i64);
    } else {
      return Fail(where, "expected a number");
    }
    if (!std::isfinite(*v)) return Fail(where, "not a finite number");
    return true;
  }
  // A blob's value: a number that a float32 holds (a float64 beyond its range would read as
  // infinity).
  bool Float32(const msgpack_object& o, const std::string& where, float* v) {
    double d = 0;
    if (!Number(o, where, &d)) return false;
    if (std::fabs(d) > std::numeric_limits<float>::max())
      return Fail(where, "beyond a float32's range");
    *v = static_cast<float>(d);
    return true;
  }
  bool Str(const msgpack_object& o, const std::string& where, std::string* s,
           size_t max = kMaxName) {
    if (o.type != MSGPACK_OBJECT_STR) return Fail(where, "expected a string");
    if (o.via.str.size > max) return Fail(where, "string longer than " + std::to_string(max));
    s->assign(o.via.str.ptr, o.via.str.size);
    return true;
  }
};

// A number without a message (the blobs' fast path).
bool NumberOf(const msgpack_object& o, double* v) {
  if (o.type == MSGPACK_OBJECT_FLOAT32 || o.type == MSGPACK_OBJECT_FLOAT64)
    *v = o.via.f64;
  else if (o.type == MSGPACK_OBJECT_POSITIVE_INTEGER)
    *v = static_cast<double>(o.via.u64);
  else if (o.type == MSGPACK_OBJECT_NEGATIVE_INTEGER)
    *v = static_cast<double>(o.via.i64);
  else
    return false;
  return std::isfinite(*v);
}

// A blob read without building field names; false when anything is off (then read again by
// ReadBlob for the message).
bool ReadBlobFast(const msgpack_object& o, Observation* b) {
  if (o.type != MSGPACK_OBJECT_ARRAY || o.via.array.size != 6) return false;
  const msgpack_object* v = o.via.array.ptr;
  double x[5];
  for (int i = 0; i < 5; ++i)
    if (!NumberOf(v[i], &x[i]) || std::fabs(x[i]) > std::numeric_limits<float>::max()) return false;
  if (v[5].type != MSGPACK_OBJECT_POSITIVE_INTEGER || v[5].via.u64 > 255) return false;
  b->x = static_cast<float>(x[0]);
  b->y = static_cast<float>(x[1]);
  b->area = static_cast<float>(x[2]);
  b->peak = static_cast<float>(x[3]);
  b->roundness = static_cast<float>(x[4]);
  b->flags = static_cast<uint8_t>(v[5].via.u64);
  return true;
}

bool ReadBlob(Reader& r, const msgpack_object& o, const std::string& where, Observation* b) {
  const msgpack_object* v;
  size_t n;
  if (!r.Array(o, where, 6, 6, &v, &n)) return false;
  int64_t flags = 0;
  if (!r.Float32(v[0], where + ".x", &b->x) || !r.Float32(v[1], where + ".y", &b->y) ||
      !r.Float32(v[2], where + ".area", &b->area) || !r.Float32(v[3], where + ".peak", &b->peak) ||
      !r.Float32(v[4], where + ".roundness", &b->roundness) ||
      !r.Int(v[5], where + ".flags", &flags))
    return false;
  if (flags < 0 || flags > 255) return r.Fail(where + ".flags", "not 0-255");
  b->flags = static_cast<uint8_t>(flags);
  return true;
}

bool ReadFrame(Reader& r, const msgpack_object* v, size_t n, NodeFrame* f) {
  if (n != 8) return r.Fail("frame", "expected 8 elements, got " + std::to_string(n));
  const msgpack_object* cams;
  size_t nc;
  if (!r.Str(v[2], "node", &f->node) || !r.Uint(v[3], "seq", &f->seq) ||
      !r.Int(v[4], "sent_clock_ns", &f->sent_clock_ns) ||
      !r.Int(v[5], "node_latency_ns", &f->node_latency_ns) || !r.Int(v[6], "frame", &f->frame) ||
      !r.Array(v[7], "cameras", 0, kMaxCameras, &cams, &nc))
    return false;
  f->cameras.resize(nc);
  for (size_t i = 0; i < nc; ++i) {
    const std::string where = "cameras[" + std::to_string(i) + "]";
    NodeCameraFrame& c = f->cameras[i];
    const msgpack_object* cv;
    size_t cn;
    const msgpack_object* blobs;
    size_t nb;
    if (!r.Array(cams[i], where, 5, 5, &cv, &cn) || !r.Str(cv[0], where + ".name", &c.name) ||
        !r.Uint(cv[1], where + ".frame_id", &c.frame_id) ||
        !r.Int(cv[2], where + ".device_timestamp_ns", &c.device_timestamp_ns) ||
        !r.Int(cv[3], where + ".grab_clock_ns", &c.grab_clock_ns) ||
        !r.Array(cv[4], where + ".blobs", 0, kMaxBlobs, &blobs, &nb))
      return false;
    if (c.name.empty()) return r.Fail(where + ".name", "empty");
    c.blobs.resize(nb);
    for (size_t b = 0; b < nb; ++b)
      if (!ReadBlobFast(blobs[b], &c.blobs[b]) &&
          !ReadBlob(r, blobs[b], where + ".blobs[" + std::to_string(b) + "]", &c.blobs[b]))
        return false;
  }
  return true;
}

bool ReadStatus(Reader& r, const msgpack_object* v, size_t n, NodeStatus* s) {
  if (n != 6) return r.Fail("status", "expected 6 elements, got " + std::to_string(n));
  const msgpack_object* cams;
  size_t nc;
  if (!r.Str(v[2], "node", &s->node) || !r.Uint(v[3], "frames_sent", &s->frames_sent) ||
      !r.Int(v[4], "sent_clock_ns", &s->sent_clock_ns) ||
      !r.Array(v[5], "cameras", 0, kMaxCameras, &cams, &nc))
    return false;
  s->cameras.resize(nc);
  for (size_t i = 0; i < nc; ++i) {
    const std::string where = "cameras[" + std::to_string(i) + "]";
    NodeCameraStatus& c = s->cameras[i];
    const msgpack_object* cv;
    size_t cn;
    if (!r.Array(cams[i], where, 9, 9, &cv, &cn) || !r.Str(cv[0], where + ".name", &c.name) ||
        !r.Str(cv[1], where + ".state", &c.state) || !r.Uint(cv[2], where + ".frames", &c.frames) ||
        !r.Uint(cv[3], where + ".dropped", &c.dropped) ||
        !r.Uint(cv[4], where + ".incomplete", &c.incomplete) ||
        !r.Uint(cv[5], where + ".timeouts", &c.timeouts) ||
        !r.Uint(cv[6], where + ".lost", &c.lost) || !r.Number(cv[7], where + ".fps", &c.fps) ||
        !r.Str(cv[8], where + ".error", &c.error, 4096))
      return false;
    if (c.name.empty()) return r.Fail(where + ".name", "empty");
  }
  return true;
}

}  // namespace

std::string EncodeNodeFrame(const NodeFrame& f) {
  Packer p;
  p.Array(8);
  p.Int(kNodeSchemaVersion);
  p.Str("frame");
  p.Str(f.node);
  p.Uint(f.seq);
  p.Int(f.sent_clock_ns);
  p.Int(f.node_latency_ns);
  p.Int(f.frame);
  p.Array(f.cameras.size());
  for (const NodeCameraFrame& c : f.cameras) {
    p.Array(5);
    p.Str(c.name);
    p.Uint(c.frame_id);
    p.Int(c.device_timestamp_ns);
    p.Int(c.grab_clock_ns);
    p.Array(c.blobs.size());
    for (const Observation& b : c.blobs) {
      p.Array(6);
      p.Float(b.x);
      p.Float(b.y);
      p.Float(b.area);
      p.Float(b.peak);
      p.Float(b.roundness);
      p.Int(b.flags);
    }
  }
  return p.Take();
}

std::string EncodeNodeStatus(const NodeStatus& s) {
  Packer p;
  p.Array(6);
  p.Int(kNodeSchemaVersion);
  p.Str("status");
  p.Str(s.node);
  p.Uint(s.frames_sent);
  p.Int(s.sent_clock_ns);
  p.Array(s.cameras.size());
  for (const NodeCameraStatus& c : s.cameras) {
    p.Array(9);
    p.Str(c.name);
    p.Str(c.state);
    p.Uint(c.frames);
    p.Uint(c.dropped);
    p.Uint(c.incomplete);
    p.Uint(c.timeouts);
    p.Uint(c.lost);
    p.Double(c.fps);
    p.Str(c.error);
  }
  return p.Take();
}

// Walks one MessagePack object without allocating, for the declared counts and lengths: every
// element of an array or map takes a byte at least, so a count beyond the bytes left (or a length
// beyond them) belongs to no real message. msgpack-c allocates a container's elements as soon as
// it reads the count; this keeps a few bytes from making it ask for gigabytes.
enum class Scan { kOk, kCut, kNever, kTooLarge };
Scan ScanSizes(const uint8_t* p, size_t size) {
  size_t i = 0;
  uint64_t pending = 1;  // objects still to read
  auto big_endian = [&](int bytes, uint64_t* v) {
    if (size - i < static_cast<size_t>(bytes)) return false;
    *v = 0;
    for (int k = 0; k < bytes; ++k) *v = (*v << 8) | p[i++];
    return true;
  };
  while (pending > 0) {
    if (i >= size) return Scan::kCut;
    const uint8_t t = p[i++];
    --pending;
    uint64_t skip = 0, items = 0;  // payload bytes; objects that follow
    bool ok = true;
    if (t <= 0x7f || t >= 0xe0) {  // positive and negative fixint
    } else if (t <= 0x8f) {
      items = 2u * (t & 0x0fu);  // fixmap
    } else if (t <= 0x9f) {
      items = t & 0x0fu;  // fixarray
    } else if (t <= 0xbf) {
      skip = t & 0x1fu;  // fixstr
    } else {
      switch (t) {
        case 0xc0:
        case 0xc2:
        case 0xc3:
          break;  // nil, false, true
        case 0xc1:
          return Scan::kNever;
        case 0xc4:
        case 0xd9:
          ok = big_endian(1, &skip);
          break;  // bin8, str8
        case 0xc5:
        case 0xda:
          ok = big_endian(2, &skip);
          break;
        case 0xc6:
        case 0xdb:
          ok = big_endian(4, &skip);
          break;
        case 0xc7:
          ok = big_endian(1, &skip);
          ++skip;
          break;  // ext: length, then its type
        case 0xc8:
          ok = big_endian(2, &skip);
          ++skip;
          break;
        case 0xc9:
          ok = big_endian(4, &skip);
          ++skip;
          break;
        case 0xcc:
        case 0xd0:
          skip = 1;
          break;
        case 0xcd:
        case 0xd1:
          skip = 2;
          break;
        case 0xca:
        case 0xce:
        case 0xd2:
          skip = 4;
          break;
        case 0xcb:
        case 0xcf:
        case 0xd3:
          skip = 8;
          break;
        case 0xd4:
          skip = 2;
          break;  // fixext 1, 2, 4, 8, 16 and their type
        case 0xd5:
          skip = 3;
          break;
        case 0xd6:
          skip = 5;
          break;
        case 0xd7:
          skip = 9;
          break;
        case 0xd8:
          skip = 17;
          break;
        case 0xdc:
          ok = big_endian(2, &items);
          break;  // array16, array32
        case 0xdd:
          ok = big_endian(4, &items);
          break;
        case 0xde:
          ok = big_endian(2, &items);
          items *= 2;
          break;  // map16, map32
        case 0xdf:
          ok = big_endian(4, &items);
          items *= 2;
          break;
      }
    }
    if (!ok) return Scan::kCut;
    if (skip > size - i) return skip > (1u << 30) ? Scan::kTooLarge : Scan::kCut;
    i += skip;
    if (items > size - i) return Scan::kTooLarge;
    pending += items;
  }
  return Scan::kOk;
}

bool DecodeNodeMessage(const void* data, size_t size, NodeMessage* out, std::string* error) {
  switch (ScanSizes(static_cast<const uint8_t*>(data), size)) {
    case Scan::kOk:
      break;
    case Scan::kCut:
      *error = "not MessagePack: cut short";
      return false;
    case Scan::kNever:
      *error = "not MessagePack";
      return false;
    case Scan::kTooLarge:
      *error = "not MessagePack: a count or length beyond the message's " + std::to_string(size) +
               " bytes";
      return false;
  }
  msgpack_unpacked msg;
  msgpack_unpacked_init(&msg);
  std::unique_ptr<msgpack_unpacked, void (*)(msgpack_unpacked*)> guard(&msg,
                                                                       msgpack_unpacked_destroy);
  size_t off = 0;
  const msgpack_unpack_return ret =
      msgpack_unpack_next(&msg, static_cast<const char*>(data), size, &off);
  if (ret != MSGPACK_UNPACK_SUCCESS) {
    *error = ret == MSGPACK_UNPACK_CONTINUE      ? "not MessagePack: cut short"
             : ret == MSGPACK_UNPACK_NOMEM_ERROR ? "not MessagePack: sizes beyond any message"
                                                 : "not MessagePack";
    return false;
  }
  if (off != size) {
    *error = "not one MessagePack message: " + std::to_string(size - off) + " bytes after its end";
    return false;
  }
  Reader r{error};
  const msgpack_object* v;
  size_t n;
  if (!r.Array(msg.data, "message", 2, 64, &v, &n)) return false;
  int64_t version;
  if (!r.Int(v[0], "schema version", &version)) return false;
  if (version != kNodeSchemaVersion)
    return r.Fail("schema version", std::to_string(version) + " (this side speaks yubi.node/" +
                                        std::to_string(kNodeSchemaVersion) + ")");
  std::string kind;
  if (!r.Str(v[1], "kind", &kind)) return false;
  if (kind == "frame") {
    out->kind = NodeMessage::Kind::kFrame;
    return ReadFrame(r, v, n, &out->frame);
  }
  if (kind == "status") {
    out->kind = NodeMessage::Kind::kStatus;
    return ReadStatus(r, v, n, &out->status);
  }
  return r.Fail("kind", "unknown message kind '" + kind + "' (expected frame or status)");
}

}  // namespace yubi
