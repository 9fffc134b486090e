// The design-search run of `fizzy optimize` as a library call: options checked before
// anything is written, a fresh run, a resume that may not change a setting, and the
// summary the CLI prints.
#include "experiments/design_search_run.hpp"

#include <sstream>

#include <catch2/catch.hpp>

#include "common/error.hpp"
#include "experiments/jobs.hpp"
#include "tests/scratch.hpp"

namespace fizzy::experiments {
namespace {

namespace fs = std::filesystem;

DesignSearchRunOptions tiny(const fs::path& dir) {
  DesignSearchRunOptions o;
  o.dir = dir;
  o.population = 4;
  o.generations = 2;
  o.trials = 2;
  o.seed = 3;
  o.threads = 1;
  o.plot = false;
  return o;
}

TEST_CASE("design-search run: option rules name the field", "[experiments][design_search_run]") {
  DesignSearchRunOptions o;
  std::string why;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "dir must name the run folder");
  o.dir = "x";
  CHECK(o.IsValid());
  o.trials = 0;
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "trials must be >= 1");
  o.trials.reset();
  o.objective = "sac";
  CHECK_FALSE(o.IsValid(&why));
  CHECK(why == "objective must be vmc or ppo (got 'sac')");
}

TEST_CASE("design-search run: fresh run, summary, refused conflicting resume", "[experiments][design_search_run]") {
  test::ScratchDir s("design_search_run");
  const fs::path dir = s.path("run");
  JobPool pool(run_job);
  std::ostringstream log;

  DesignSearchRunOptions o = tiny(dir);
  o.stop_after = 1;
  const DesignSearchRunResult first = run_design_search_folder(o, pool, log);
  CHECK_FALSE(first.result.finished);
  CHECK(first.summary.at("finished") == false);
  CHECK(first.summary.at("generations_done") == 1);
  CHECK(log.str().rfind("gen   1/2", 0) == 0);

  // Nothing written by a refused call: the run folder is not a fresh one any more, and a
  // resume may not change the trials.
  const std::string checkpoint = test::slurp(dir / "checkpoint.json");
  CHECK_THROWS_WITH(run_design_search_folder(tiny(dir), pool, log), Catch::Contains("already holds a run"));
  DesignSearchRunOptions r;
  r.dir = dir;
  r.resume = true;
  r.trials = 3;
  CHECK_THROWS_WITH(run_design_search_folder(r, pool, log),
                    "--resume: --trials 3 conflicts with the checkpoint's 2");
  CHECK(test::slurp(dir / "checkpoint.json") == checkpoint);

  // The resume ends as an uninterrupted run does.
  r.trials.reset();
  r.plot = false;
  const DesignSearchRunResult resumed = run_design_search_folder(r, pool, log);
  const fs::path dir2 = s.path("whole");
  const DesignSearchRunResult whole = run_design_search_folder(tiny(dir2), pool, log);
  REQUIRE(resumed.result.finished);
  CHECK(resumed.result.best_score == whole.result.best_score);
  CHECK(resumed.summary.at("best_design") == whole.summary.at("best_design"));
  CHECK(resumed.summary.at("table_ii") == whole.table_ii);
  CHECK(whole.summary.at("evaluations") == 8);
  CHECK(table_ii_text(whole.table_ii).rfind("Table II (design parameters)\n", 0) == 0);
}

}  // namespace
}  // namespace fizzy::experiments
