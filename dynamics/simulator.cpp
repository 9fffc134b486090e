// The names of the contact modes and models (dynamics/simulator.hpp), and how a record and a
// resume name the model: one reading and one refusal for every command.
#include "dynamics/simulator.hpp"

#include <nlohmann/json.hpp>

#include "common/error.hpp"

namespace fizzy {

std::string to_string(ContactMode m) {
  switch (m) {
    case ContactMode::kRolling: return "rolling";
    case ContactMode::kSliding: return "sliding";
    case ContactMode::kFlight: return "flight";
  }
  return "?";
}

namespace {
// The model a name names, if any: the one list of names, for the flag and for records.
std::optional<ContactModel> contact_model_named(std::string_view name) {
  if (name == "rolling") return ContactModel::kRolling;
  if (name == "hybrid") return ContactModel::kHybrid;
  return std::nullopt;
}
}  // namespace

ContactModel parse_contact_model(const std::string& name) {
  if (const auto m = contact_model_named(name)) return *m;
  throw InputError("--contact: unknown contact model '" + name + "' (allowed: rolling, hybrid)");
}

std::string to_string(ContactModel m) {
  return m == ContactModel::kHybrid ? "hybrid" : "rolling";
}

ContactModel recorded_contact(const nlohmann::json& record, std::string_view where) {
  if (!record.is_object() || !record.contains("contact")) return ContactModel::kRolling;
  const nlohmann::json& c = record.at("contact");
  if (c.is_string()) {
    if (const auto m = contact_model_named(c.get_ref<const std::string&>())) return *m;
  }
  throw InputError(std::string(where) + ": \"contact\" must be \"rolling\" or \"hybrid\" (absent: rolling), not " +
                   c.dump());
}

std::string resume_record_where(const std::filesystem::path& file, std::string_view record) {
  return "--resume: '" + file.string() + "' " + std::string(record);
}

void require_recorded_contact(ContactModel asked, ContactModel recorded, std::string_view run_dir) {
  if (asked == recorded) return;
  throw InputError("--contact " + to_string(asked) + ": the run in '" + std::string(run_dir) +
                   "' is under --contact " + to_string(recorded) + "; resume it without --contact (or with --contact " +
                   to_string(recorded) + ")");
}

void require_resumed_contact(ContactModel asked, const nlohmann::json& settings,
                             const std::filesystem::path& file, std::string_view run_dir) {
  require_recorded_contact(asked, recorded_contact(settings, resume_record_where(file, "settings")), run_dir);
}

}  // namespace fizzy
