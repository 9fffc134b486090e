// The singularity study (controllers/singularity.hpp): options checked, both settings run on
// the same trials, counts consistent with each other, results independent of thread count.
#include "controllers/singularity.hpp"

#include <catch2/catch.hpp>

using namespace fizzy;

TEST_CASE("singularity: invalid options are refused", "[singularity]") {
  SingularityOptions o;
  CHECK(o.IsValid());
  o.trials = 0;
  CHECK_FALSE(o.IsValid());
}

TEST_CASE("singularity: same trials for both settings, consistent counts, any thread count", "[singularity]") {
  SingularityOptions o;
  o.trials = 6;
  o.seed = 3;
  o.threads = 1;
  const Design d = preset_design("original");
  const auto one = singularity_study(d, o);
  o.threads = 2;
  const auto two = singularity_study(d, o);
  REQUIRE(one.size() == 2);
  REQUIRE(two.size() == 2);
  CHECK(one[0].stiffen);
  CHECK_FALSE(one[1].stiffen);
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK(to_json(one[k]) == to_json(two[k]));  // bitwise, whatever the threads
    const SingularityRun& r = one[k];
    REQUIRE(r.trials.size() == 6);
    long binned = 0, successes = 0;
    for (const auto& b : r.bins) binned += b.trials;
    CHECK(binned == 6);
    for (std::size_t i = 0; i < r.trials.size(); ++i) {
      const SingularityTrial& t = r.trials[i];
      CHECK(t.initial_abs_s == one[0].trials[i].initial_abs_s);  // the same start on both settings
      CHECK(t.initial_abs_s >= 0.0);
      CHECK(t.initial_abs_s <= 1.0);
      CHECK(t.singular_ticks <= t.ticks);
      CHECK(t.escapes <= t.entries);
      successes += t.success;
    }
    CHECK(r.success_rate == Approx(successes / 6.0));
    CHECK(r.entered_rate >= 0.0);
    CHECK(r.entered_rate <= 1.0);
  }
}
