// yubi calibrate subject: learns one person's segment lengths from a range-of-motion capture.
#include <cstdio>
#include <memory>

#include "server/config.h"
#include "tools/yubi/commands.h"
#include "tracking/labeler.h"
#include "tracking/marker_set.h"
#include "tracking/reconstruction.h"

namespace yubi::tools {
namespace {

struct SubjectArgs {
  std::string recording;
  std::string out;
  std::string config = YUBI_DEFAULT_CONFIG;
  std::string marker_set;
  std::string name;
  std::string rig;
  bool from_blobs = false;
};

void RunSubject(const SubjectArgs& a) {
  const Config config = Config::Load(a.config);
  const std::string set_path = a.marker_set.empty() ? config.marker_set_path : a.marker_set;
  if (set_path.empty()) throw InputError("calibrate subject: give the nominal marker set (--marker-set)");
  const MarkerSet nominal = MarkerSet::Load(set_path);
  const RecordingReader rec = RecordingReader::Open(a.recording);
  const Rig rig = RigForRecording(rec, a.rig);
  Reconstructor reconstructor(rig, config.reconstruction);
  std::vector<std::vector<Point3D>> frames;
  std::vector<Point3D> points;
  ForEachFrameSet(rec, config.detection, a.from_blobs, 2, "calibrate subject",
                  [&](int64_t, int64_t, const std::vector<const std::vector<Observation>*>& obs) {
                    reconstructor.Reconstruct(obs, &points);
                    frames.push_back(points);
                  });
  SubjectCalibrationOptions o;
  o.subject_name = a.name;
  SubjectCalibrationReport report;
  const MarkerSet subject = CalibrateSubject(frames, nominal, o, &report);
  subject.Save(a.out);
  std::printf("subject %s: %lld of %lld frames used, size %.3f of the nominal hand\n",
              a.name.empty() ? "(unnamed)" : a.name.c_str(), static_cast<long long>(report.frames_used),
              static_cast<long long>(report.frames), report.scale);
  std::printf("segment,samples,learnt,median_mm,sd_mm,min_seen_mm,max_seen_mm\n");
  for (const auto& s : report.segments)
    std::printf("%s-%s,%lld,%s,%.2f,%.2f,%.2f,%.2f\n", s.from.c_str(), s.to.c_str(),
                static_cast<long long>(s.samples), s.learnt ? "yes" : "no (nominal kept)", s.median_mm,
                s.sd_mm, s.min_seen_mm, s.max_seen_mm);
  std::printf("wrote %s\n", a.out.c_str());
}

}  // namespace

void AddCalibrateSubjectCommand(CLI::App* calibrate) {
  auto args = std::make_shared<SubjectArgs>();
  CLI::App* cmd = calibrate->add_subcommand(
      "subject", "Learn one person's segment lengths from a range-of-motion recording");
  cmd->add_option("--recording", args->recording, "Recording of the subject moving the fingers")->required();
  cmd->add_option("--out", args->out, "Marker set file to write for this subject")->required();
  cmd->add_option("--config", args->config, "Session config (detection, reconstruction, marker set)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--marker-set", args->marker_set, "Nominal marker set (default: the config's)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--name", args->name, "The subject's name or id, kept in the file");
  cmd->add_option("--rig", args->rig, "Rig (default: the recording's)")->check(CLI::ExistingFile);
  cmd->add_flag("--from-blobs", args->from_blobs, "Use the recorded 2-D observations, not the video");
  cmd->callback([args] { RunSubject(*args); });
}

}  // namespace yubi::tools
