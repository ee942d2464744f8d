// The YAML files yubi reads that stand alone, parsed from memory as their loaders parse a file's
// text: a rig (calibration/rig.cc), a marker set (tracking/marker_set.cc), a subject's hand
// (sim/hand.cc) and a regression model (model/model.cc). One target a format, chosen at build time
// by YUBI_FUZZ_YAML_KIND, so that each one's corpus stays of its own format.

#include <cstdint>
#include <string>

#include "fuzz/fuzz_util.h"
#include "util/yaml.h"
// Each target links its format's library alone, and sees only its headers.
#if YUBI_FUZZ_YAML_KIND == 1
#include "calibration/rig.h"
#elif YUBI_FUZZ_YAML_KIND == 2
#include "tracking/marker_set.h"
#elif YUBI_FUZZ_YAML_KIND == 3
#include "sim/hand.h"
#elif YUBI_FUZZ_YAML_KIND == 4
#include "model/model.h"
#endif

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(yubi::fuzz::AsText(data, size));
  yubi::fuzz::ExpectInputErrorOnly([&] {
    const yubi::YamlNode root = yubi::YamlNode::LoadString(text, "fuzz.yaml");
#if YUBI_FUZZ_YAML_KIND == 1
    const yubi::Rig rig = yubi::Rig::FromYaml(root);
    (void)rig.ToYamlString();
#elif YUBI_FUZZ_YAML_KIND == 2
    const yubi::MarkerSet set = yubi::MarkerSet::FromYaml(root);
    (void)set.ToYamlString();
#elif YUBI_FUZZ_YAML_KIND == 3
    (void)yubi::HandParams::FromYaml(root);
#elif YUBI_FUZZ_YAML_KIND == 4
    const yubi::RegressionModel model = yubi::RegressionModel::FromYaml(root);
    (void)model.ToYamlString();
#else
#error "YUBI_FUZZ_YAML_KIND must be 1 (rig), 2 (marker set), 3 (subject) or 4 (model)"
#endif
  });
  return 0;
}
