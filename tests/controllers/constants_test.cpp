// The --constants presets (controllers/constants.hpp): the SPEC set is the defaults of the
// design presets and VMC, files parse strictly, and a design file's explicit motor fields
// win over the preset's.
#include "controllers/constants.hpp"

#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "common/io.hpp"
#include "tests/scratch.hpp"

namespace fizzy {
namespace {

namespace fs = std::filesystem;

TEST_CASE("constants presets: spec is the SPEC set, files parse, bad names are input errors", "[constants]") {
  const ModelConstants spec = constants_preset("spec");
  CHECK(spec.tau_max == 0.2);
  CHECK(spec.no_load_speed == 20.0);
  CHECK(spec.K == VmcOptions{}.K);
  CHECK(spec.epsilon == VmcOptions{}.epsilon);
  CHECK(spec.carrot == VmcOptions{}.carrot);
  // The fitted preset is a valid set (docs/calibration.md gives its run), different from the SPEC's.
  const ModelConstants cal = constants_preset("paper-calibrated");
  std::string why;
  CHECK(cal.IsValid(&why));
  CHECK(cal.tau_max != spec.tau_max);
  CHECK(design_error(preset_design("optimized", cal.motor())).empty());
  CHECK(cal.vmc().IsValid(&why));
  // The rule of --vmc-* over --constants: a given option wins, the others come from the set,
  // stiffen is kept.
  VmcOptions mine;
  mine.K = 7.0;
  mine.epsilon = 0.9;
  mine.carrot = 0.3;
  mine.stiffen = false;
  const VmcOptions none = cal.vmc(mine);
  CHECK((none.K == cal.K && none.epsilon == cal.epsilon && none.carrot == cal.carrot && !none.stiffen));
  const VmcOptions k_eps = cal.vmc(mine, {.K = true, .epsilon = true});
  CHECK((k_eps.K == 7.0 && k_eps.epsilon == 0.9 && k_eps.carrot == cal.carrot));
  const VmcOptions carrot = cal.vmc(mine, {.carrot = true});
  CHECK((carrot.K == cal.K && carrot.epsilon == cal.epsilon && carrot.carrot == 0.3));
  // The SPEC set applied to a design preset is the design preset.
  CHECK(design_to_json(preset_design("original", spec.motor())) == design_to_json(preset_design("original")));
  test::ScratchDir scratch("calib_presets");
  const fs::path file = scratch.path("c.json");
  write_text_atomic(file, R"({"tau_max": 0.05, "K": 12})");
  const ModelConstants c = constants_preset(file.string());
  CHECK(c.tau_max == 0.05);
  CHECK(c.K == 12.0);
  CHECK(c.no_load_speed == 20.0);
  // A calibration.json's "constants" are read.
  write_text_atomic(scratch.path("cal.json"), R"({"format": "x", "constants": {"carrot": 2.5}})");
  CHECK(constants_preset(scratch.path("cal.json").string()).carrot == 2.5);
  CHECK_THROWS_WITH(constants_preset("nope"), Catch::Contains("neither a preset"));
  write_text_atomic(scratch.path("bad.json"), R"({"tau_max": -1})");
  CHECK_THROWS_WITH(constants_preset(scratch.path("bad.json").string()), Catch::Contains("tau_max must be > 0"));
  write_text_atomic(scratch.path("typo.json"), R"({"tau": 1})");
  CHECK_THROWS_WITH(constants_preset(scratch.path("typo.json").string()), Catch::Contains("unknown field"));
  // A design file's explicit motor wins; a "preset" object takes the constants' motor.
  const MotorConstants m{0.05, 7.0};
  write_text_atomic(scratch.path("p.json"), R"({"preset": "optimized", "tau_max": 0.3})");
  const Design d = load_design_arg(scratch.path("p.json").string(), m);
  CHECK(d.tau_max == 0.3);
  CHECK(d.no_load_speed == 7.0);
  CHECK(load_design_arg("original", m).tau_max == 0.05);
}

}  // namespace
}  // namespace fizzy
