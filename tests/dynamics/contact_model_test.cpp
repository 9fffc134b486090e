// The contact model a record names and the refusal of a resume under another one
// (dynamics/simulator.hpp): the one reading and the one wording every resuming command
// (calibrate, codesign, optimize, train, study proxy-fidelity) uses.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "dynamics/simulator.hpp"

using namespace fizzy;
using nlohmann::json;

TEST_CASE("recorded_contact: absent reads as rolling, the names as themselves, anything else one error naming field and file",
          "[contact][options]") {
  const std::string where = "--resume: '/runs/a/checkpoint.json' settings";
  // Every record from before the hybrid model, and every rolling one, has no "contact".
  CHECK(recorded_contact(json{{"seed", 3}}, where) == ContactModel::kRolling);
  CHECK(recorded_contact(json::object(), where) == ContactModel::kRolling);
  CHECK(recorded_contact(json(), where) == ContactModel::kRolling);  // not an object: the caller refuses it
  CHECK(recorded_contact(json{{"contact", "hybrid"}}, where) == ContactModel::kHybrid);
  CHECK(recorded_contact(json{{"contact", "rolling"}}, where) == ContactModel::kRolling);
  // A wrong name, a wrong type, a null, a case variant: the same one line, naming where
  // (file and record), the field, the allowed values and what was found.
  for (const json& bad : {json("soft"), json(3), json(nullptr), json("Hybrid"), json::array({"hybrid"})}) {
    INFO(bad.dump());
    const std::string want = where + ": \"contact\" must be \"rolling\" or \"hybrid\" (absent: rolling), not " + bad.dump();
    CHECK_THROWS_AS(recorded_contact(json{{"contact", bad}}, where), InputError);
    CHECK_THROWS_WITH(recorded_contact(json{{"contact", bad}}, where), want);
  }
}

TEST_CASE("resume_record_where: the one wording of a resumed run's record, its file first", "[contact][options]") {
  // The `where` every resuming command gives recorded_contact (calibrate, codesign, optimize,
  // train, study proxy-fidelity: their tests pin it at each call).
  CHECK(resume_record_where("/runs/a/checkpoint.json", "settings") == "--resume: '/runs/a/checkpoint.json' settings");
  CHECK(resume_record_where("/runs/a/checkpoint.json", "settings.objective.training") ==
        "--resume: '/runs/a/checkpoint.json' settings.objective.training");
  CHECK(resume_record_where("rel/study.json", "config") == "--resume: 'rel/study.json' config");
  CHECK_THROWS_WITH(recorded_contact(json{{"contact", "soft"}}, resume_record_where("/r/checkpoint.json", "config")),
                    "--resume: '/r/checkpoint.json' config: \"contact\" must be \"rolling\" or \"hybrid\" (absent: "
                    "rolling), not \"soft\"");
}

TEST_CASE("require_recorded_contact: the same model passes, another is refused naming both and the way to resume",
          "[contact][options]") {
  for (const ContactModel m : {ContactModel::kRolling, ContactModel::kHybrid}) {
    CHECK_NOTHROW(require_recorded_contact(m, m, "/runs/a"));
  }
  CHECK_THROWS_AS(require_recorded_contact(ContactModel::kHybrid, ContactModel::kRolling, "/runs/a"), InputError);
  CHECK_THROWS_WITH(require_recorded_contact(ContactModel::kHybrid, ContactModel::kRolling, "/runs/a"),
                    "--contact hybrid: the run in '/runs/a' is under --contact rolling; resume it without --contact "
                    "(or with --contact rolling)");
  CHECK_THROWS_WITH(require_recorded_contact(ContactModel::kRolling, ContactModel::kHybrid, "/runs/b"),
                    "--contact rolling: the run in '/runs/b' is under --contact hybrid; resume it without --contact "
                    "(or with --contact hybrid)");
}
