// Design presets, validation and JSON round trip.
#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "common/paper.hpp"
#include "dynamics/design.hpp"
#include "dynamics/model.hpp"

using namespace fizzy;

TEST_CASE("presets match paper Table II in SI units", "[design]") {
  const Design o = preset_design("original");
  CHECK(o.m_s == Approx(0.150));
  CHECK(o.b == Approx(0.0248));
  REQUIRE(o.no_load_speed.has_value());
  const Design p = preset_design("optimized");
  CHECK(p.m_b == Approx(0.2765));
  CHECK(p.r == Approx(0.0487));
  // The presets are the one copy of the paper's Table II (common/paper.hpp), exactly.
  CHECK(design_params(o) == paper::kTableIIOriginal);
  CHECK(design_params(p) == paper::kTableIIOptimized);
  CHECK_THROWS_AS(preset_design("fast"), InputError);
}

TEST_CASE("non-physical designs are rejected with the rule named", "[design]") {
  Design d = preset_design("original");
  d.b = 0.09;  // block reach 0.1216 > R
  CHECK_THROWS_WITH(validate(d), Catch::Contains("leave the shell"));
  d = preset_design("original");
  d.m_b = 0.0;
  CHECK_THROWS_WITH(validate(d), Catch::Contains("m_b must be > 0"));
  d = preset_design("original");
  d.r = std::nan("");
  CHECK_THROWS_WITH(validate(d), Catch::Contains("r must be finite"));
  d = preset_design("original");
  d.b = 0.1;
  CHECK_THROWS_WITH(validate(d), Catch::Contains("b must be < R"));
  CHECK_THROWS_AS(Model(d), InputError);
}

TEST_CASE("design_error names the first rule validate() throws for, without throwing", "[design]") {
  CHECK(design_error(preset_design("optimized")).empty());
  Design d = preset_design("original");
  d.r = std::nan("");  // breaks "r must be finite" first, then the reach rule
  CHECK(design_error(d) == "r must be finite");
  CHECK_THROWS_WITH(validate(d), "non-physical design: r must be finite");
  d = preset_design("original");
  d.m_b = 0.0;
  d.g = -1.0;
  CHECK(design_error(d) == "m_b must be > 0");
}

TEST_CASE("design JSON is strict and round-trips", "[design]") {
  const Design o = preset_design("optimized");
  const Design back = design_from_json(design_to_json(o));
  CHECK(design_params(back) == design_params(o));
  CHECK(back.no_load_speed == o.no_load_speed);
  CHECK_THROWS_WITH(design_from_json({{"preset", "original"}, {"mass", 1.0}}),
                    Catch::Contains("unknown field 'design.mass'"));
  CHECK_THROWS_WITH(design_from_json({{"preset", "original"}, {"m_b", "heavy"}}),
                    Catch::Contains("'design.m_b' must be a number"));
  nlohmann::json full = design_to_json(o);
  full.erase("tau_max");
  CHECK_THROWS_WITH(design_from_json(full), Catch::Contains("missing field 'design.tau_max'"));
}
