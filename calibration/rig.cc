#include "calibration/rig.h"

#include <cmath>
#include <fstream>
#include <set>

#include "util/file.h"

namespace yubi {

int Rig::Find(const std::string& name) const {
  for (size_t i = 0; i < cameras.size(); ++i)
    if (cameras[i].name == name) return static_cast<int>(i);
  return -1;
}

Rig Rig::Scaled(double factor) const {
  Rig out = *this;
  for (PinholeCamera& c : out.cameras) {
    c.width = static_cast<int>(c.width * factor);
    c.height = static_cast<int>(c.height * factor);
    c.fx *= factor;
    c.fy *= factor;
    c.cx = (c.cx + 0.5) * factor - 0.5;
    c.cy = (c.cy + 0.5) * factor - 0.5;
  }
  return out;
}

const PinholeCamera* Rig::Get(const std::string& name) const {
  const int i = Find(name);
  return i < 0 ? nullptr : &cameras[i];
}

namespace {

// Numbers; with `text`, lists of strings go there.
std::map<std::string, double> ReadQuality(
    const YamlNode& q, std::map<std::string, std::vector<std::string>>* text = nullptr) {
  std::map<std::string, double> out;
  q.RequireMap();
  for (const auto& kv : q.raw()) {
    const std::string key = kv.first.Scalar();
    if (text != nullptr && q[key].IsSequence()) {
      auto& lines = (*text)[key];
      for (size_t i = 0; i < q[key].size(); ++i) lines.push_back(q[key][i].AsString());
      continue;
    }
    out[key] = q[key].AsDouble();
  }
  return out;
}

PinholeCamera ReadCamera(const YamlNode& c) {
  c.CheckKeys(
      {"name", "width", "height", "camera_matrix", "dist_coeffs", "cam_from_world", "quality"});
  PinholeCamera cam;
  cam.name = c["name"].AsString();
  if (cam.name.empty()) c["name"].Fail("camera name must not be empty");
  cam.width = static_cast<int>(c["width"].AsInt(1, 65536));
  cam.height = static_cast<int>(c["height"].AsInt(1, 65536));
  const auto k = c["camera_matrix"].AsDoubles(4);
  if (k[0] <= 0 || k[1] <= 0) c["camera_matrix"].Fail("focal lengths fx, fy must be positive");
  cam.fx = k[0];
  cam.fy = k[1];
  cam.cx = k[2];
  cam.cy = k[3];
  const auto d = c["dist_coeffs"].AsDoubles(5);
  for (int i = 0; i < 5; ++i) cam.dist[i] = d[i];
  const YamlNode pose = c["cam_from_world"];
  pose.CheckKeys({"rotation_vector", "rotation_matrix", "translation"});
  if (pose.Has("rotation_vector") == pose.Has("rotation_matrix"))
    pose.Fail("give exactly one of rotation_vector and rotation_matrix");
  if (pose.Has("rotation_vector")) {
    const auto r = pose["rotation_vector"].AsDoubles(3);
    cam.SetRotationVector(Eigen::Vector3d(r[0], r[1], r[2]));
  } else {
    const auto r = pose["rotation_matrix"].AsDoubles(9);
    Eigen::Matrix3d m;
    m << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    const double orth = (m * m.transpose() - Eigen::Matrix3d::Identity()).norm();
    if (orth > 1e-6 || m.determinant() < 0)
      pose["rotation_matrix"].Fail("not a rotation matrix (orthonormal, determinant +1)");
    cam.rotation = m;
  }
  const auto t = pose["translation"].AsDoubles(3);
  cam.translation = Eigen::Vector3d(t[0], t[1], t[2]);
  return cam;
}

}  // namespace

Rig Rig::FromYaml(const YamlNode& node) {
  node.CheckKeys({"format", "cameras", "quality"});
  if (node.Has("format") && node["format"].AsString() != "yubi.rig/1")
    node["format"].Fail("unsupported format '" + node["format"].AsString() +
                        "' (expected yubi.rig/1)");
  Rig rig;
  const YamlNode cams = node["cameras"];
  cams.RequireSequence();
  if (cams.size() == 0) cams.Fail("a rig needs at least one camera");
  std::set<std::string> names;
  for (size_t i = 0; i < cams.size(); ++i) {
    PinholeCamera cam = ReadCamera(cams[i]);
    if (!names.insert(cam.name).second)
      cams[i]["name"].Fail("camera '" + cam.name + "' named twice");
    if (cams[i].Has("quality")) rig.camera_quality[cam.name] = ReadQuality(cams[i]["quality"]);
    rig.cameras.push_back(std::move(cam));
  }
  if (node.Has("quality")) rig.quality = ReadQuality(node["quality"], &rig.quality_text);
  return rig;
}

Rig Rig::Load(const std::string& path) { return FromYaml(YamlNode::LoadFile(path)); }

namespace {
void EmitDoubles(YAML::Emitter& out, const double* v, int n) {
  out << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < n; ++i) out << v[i];
  out << YAML::EndSeq;
}
void EmitQuality(YAML::Emitter& out, const std::map<std::string, double>& q,
                 const std::map<std::string, std::vector<std::string>>& text = {}) {
  if (text.empty()) out << YAML::Flow;
  out << YAML::BeginMap;
  for (const auto& [k, v] : q) out << YAML::Key << k << YAML::Value << v;
  for (const auto& [k, lines] : text) {
    out << YAML::Key << k << YAML::Value << YAML::BeginSeq;
    for (const std::string& line : lines) out << line;
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;
}
}  // namespace

void Rig::ToYaml(YAML::Emitter& out) const {
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "yubi.rig/1";
  out << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const PinholeCamera& c : cameras) {
    out << YAML::BeginMap;
    out << YAML::Key << "name" << YAML::Value << c.name;
    out << YAML::Key << "width" << YAML::Value << c.width;
    out << YAML::Key << "height" << YAML::Value << c.height;
    const auto k = c.intrinsics();
    out << YAML::Key << "camera_matrix" << YAML::Value;
    EmitDoubles(out, k.data(), 4);
    out << YAML::Key << "dist_coeffs" << YAML::Value;
    EmitDoubles(out, c.dist.data(), 5);
    out << YAML::Key << "cam_from_world" << YAML::Value << YAML::BeginMap;
    // A row-major matrix keeps the rotation exact through a round trip.
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> r = c.rotation;
    out << YAML::Key << "rotation_matrix" << YAML::Value;
    EmitDoubles(out, r.data(), 9);
    out << YAML::Key << "translation" << YAML::Value;
    EmitDoubles(out, c.translation.data(), 3);
    out << YAML::EndMap;
    auto q = camera_quality.find(c.name);
    if (q != camera_quality.end() && !q->second.empty()) {
      out << YAML::Key << "quality" << YAML::Value;
      EmitQuality(out, q->second);
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  if (!quality.empty() || !quality_text.empty()) {
    out << YAML::Key << "quality" << YAML::Value;
    EmitQuality(out, quality, quality_text);
  }
  out << YAML::EndMap;
}

std::string Rig::ToYamlString() const {
  YAML::Emitter out;
  ToYaml(out);
  return std::string(out.c_str()) + "\n";
}

void Rig::Save(const std::string& path) const {
  const std::string text = ToYamlString();
  WriteFileAtomically(path, text);
}

}  // namespace yubi
