#include "envs/registry.h"

#include <cctype>

#include "core/error.h"
#include "envs/control/control_domain.h"  // the one place that names the built-in domains
#include "envs/manip/manip_domain.h"
#include "envs/maze/maze_domain.h"

namespace itorl::envs {
namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

nlohmann::json robot_task_preset(int train, int held_out, double alpha) {
  return nlohmann::json{{"suite",
                         {{"maps", 1},
                          {"train_demos_per_map", train},
                          {"new_demos_per_map", held_out},
                          {"new_maps", 0},
                          {"new_map_demos", 0}}},
                        {"reward", {{"alpha", alpha}}},
                        // Inputs in metres and radians: the std floor follows their scale.
                        {"normalize", {{"relative", true}}}};
}

SuiteRegistry& SuiteRegistry::global() {
  static SuiteRegistry registry = [] {
    SuiteRegistry r;
    r.add(maze_domain());
    r.add(manip_domain());
    r.add(control_domain());
    return r;
  }();
  return registry;
}

void SuiteRegistry::add(Domain domain) {
  auto refuse = [&](const std::string& why) {
    throw core::Error("", "domain", "cannot register domain '" + domain.name + "': " + why);
  };
  if (domain.name.empty()) refuse("a domain needs a name (its config section)");
  for (const char c : domain.name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_'))
      refuse("its name must be letters, digits and '_' (it is a config section)");
  if (domain.suites.empty()) refuse("it has no suites");
  if (!domain.make) refuse("it has no make() factory");
  if (!domain.preset) refuse("it has no preset() function");
  if (domain.presets.empty()) refuse("it has no presets");
  if (!domain.defaults.is_object()) refuse("its defaults must be a JSON object");
  static const char* const reserved[] = {"seed",  "threads", "ranks",  "method", "plugins",
                                         "demos", "suite",   "actor",  "critic", "sac",
                                         "bc",    "reward",  "replay", "train",  "eval"};
  for (const char* r : reserved)
    if (domain.name == r) refuse("'" + domain.name + "' is a config section of the framework");
  for (const Domain& d : domains_)
    if (d.name == domain.name) refuse("a domain of that name is registered already");
  for (SuiteEntry& s : domain.suites) {
    if (s.name.rfind(domain.name + "/", 0) != 0 || s.name.size() == domain.name.size() + 1)
      refuse("suite '" + s.name + "': a suite's name begins with '" + domain.name + "/'");
    if (s.label.empty()) s.label = s.name;
    if (s.splits.empty() || s.splits.front() != "seen")
      refuse("suite '" + s.name + "': its splits must begin with \"seen\"");
    for (size_t i = 0; i < s.splits.size(); ++i) {
      const std::string& split = s.splits[i];
      if (split != "seen" && split != "new_demo" && split != "new_map")
        refuse("suite '" + s.name + "': unknown split '" + split + "'");
      for (size_t j = 0; j < i; ++j)
        if (s.splits[j] == split) refuse("suite '" + s.name + "': split '" + split + "' twice");
    }
    if (has_suite(s.name)) refuse("suite '" + s.name + "' is registered already");
  }
  domains_.push_back(std::move(domain));
}

bool SuiteRegistry::has_suite(const std::string& name) const {
  for (const Domain& d : domains_)
    for (const SuiteEntry& s : d.suites)
      if (s.name == name) return true;
  return false;
}

const Domain& SuiteRegistry::domain_of(const std::string& name) const {
  for (const Domain& d : domains_)
    for (const SuiteEntry& s : d.suites)
      if (s.name == name) return d;
  std::string failed;
  for (const auto& e : errors_) failed += "; a registration failed: " + e;
  throw core::Error("", "suite.name",
                    "unknown suite '" + name + "' (known: " + joined(suite_names()) +
                        "; a domain in a plugin library needs --plugin" + failed + ")");
}

const SuiteEntry& SuiteRegistry::suite(const std::string& name) const {
  for (const SuiteEntry& s : domain_of(name).suites)
    if (s.name == name) return s;
  throw core::Error("", "suite.name", "unknown suite '" + name + "'");  // not reached
}

std::vector<std::string> SuiteRegistry::suite_names() const {
  std::vector<std::string> out;
  for (const Domain& d : domains_)
    for (const SuiteEntry& s : d.suites) out.push_back(s.name);
  return out;
}

std::vector<std::string> suite_names() { return SuiteRegistry::global().suite_names(); }

bool is_suite(const std::string& name) { return SuiteRegistry::global().has_suite(name); }

nlohmann::json suite_preset(const std::string& name, const std::string& preset) {
  const Domain& d = SuiteRegistry::global().domain_of(name);
  bool known = false;
  for (const auto& p : d.presets) known = known || p == preset;
  if (!known)
    throw core::Error("", "suite.preset",
                      "unknown preset '" + preset + "' (known: " + joined(d.presets) + ")");
  return d.preset(name, preset);
}

namespace {

// What a domain's factory returned, checked: a suite, of that name, whose spec holds together
// and whose envs have the same spec.
std::unique_ptr<TaskSuite> checked(std::unique_ptr<TaskSuite> suite, const std::string& name) {
  if (!suite) throw core::Error("", "suite.name", "the domain made no suite for '" + name + "'");
  if (suite->name() != name)
    throw core::Error(
        "", "suite.name",
        "the domain made suite '" + suite->name() + "' when asked for '" + name + "'");
  validate(suite->spec(), "suite " + name);
  const auto env = suite->make_env();
  if (!env) throw core::Error("", "suite.name", "suite " + name + " made no env");
  if (!same_spec(env->spec(), suite->spec()))
    throw core::Error("", "suite.name",
                      "the envs of suite " + name + " have another spec than the suite");
  return suite;
}

}  // namespace

std::unique_ptr<TaskSuite> make_suite(const SuiteOptions& suite, const nlohmann::json& section) {
  const Domain& d = SuiteRegistry::global().domain_of(suite.name);
  validate(suite);
  nlohmann::json merged = d.defaults;
  if (section.is_object()) merged.update(section, /*merge_objects=*/true);
  try {
    return checked(d.make(suite, merged), suite.name);
  } catch (const core::Error&) {
    throw;
  } catch (const nlohmann::json::exception& e) {
    throw core::Error("", d.name, std::string("not valid options: ") + e.what());
  } catch (const std::exception& e) {
    throw core::Error("", "suite.name", "suite " + suite.name + ": cannot build: " + e.what());
  }
}

std::unique_ptr<TaskSuite> make_suite(const nlohmann::json& config) {
  const SuiteOptions suite = config.at("suite").get<SuiteOptions>();
  const Domain& d = SuiteRegistry::global().domain_of(suite.name);
  return make_suite(suite, config.contains(d.name) ? config.at(d.name) : nlohmann::json::object());
}

std::unique_ptr<TaskSuite> make_preset_suite(const std::string& name, const std::string& preset) {
  const nlohmann::json overlay = suite_preset(name, preset);
  nlohmann::json config = {{"suite", SuiteOptions{}}};
  config["suite"]["name"] = name;
  config["suite"]["preset"] = preset;
  if (overlay.contains("suite")) config["suite"].update(overlay.at("suite"));
  const Domain& d = SuiteRegistry::global().domain_of(name);
  config[d.name] = overlay.contains(d.name) ? overlay.at(d.name) : nlohmann::json::object();
  return make_suite(config);
}

nlohmann::json rebuilt_env_options(const Domain& domain, const core::DemoSetSpec& spec) {
  nlohmann::json section = domain.from_demos ? nlohmann::json::object() : domain.defaults;
  if (spec.env_options.is_object()) section.update(spec.env_options, /*merge_objects=*/true);
  return section;
}

std::unique_ptr<TaskSuite> make_suite(const core::DemoSetSpec& spec, const std::string& source) {
  std::unique_ptr<TaskSuite> out;
  const Domain* d = nullptr;
  try {
    d = &SuiteRegistry::global().domain_of(spec.suite);
  } catch (const core::Error& e) {
    throw core::Error(source, "suite", e.message());
  }
  try {
    if (d->from_demos) {
      out = checked(d->from_demos(spec), spec.suite);
    } else {
      SuiteOptions suite;
      suite.name = spec.suite;
      out = checked(d->make(suite, rebuilt_env_options(*d, spec)), spec.suite);
    }
  } catch (const core::Error& e) {
    throw core::Error(source, "env_options",
                      e.field().empty() ? e.message() : e.field() + ": " + e.message());
  } catch (const nlohmann::json::exception& e) {
    throw core::Error(source, "env_options", std::string("not valid env options: ") + e.what());
  } catch (const std::exception& e) {
    throw core::Error(source, "env_options", std::string("cannot rebuild the suite: ") + e.what());
  }
  const EnvSpec& s = out->spec();
  auto check = [&](const char* field, int file_value, int suite_value) {
    if (file_value != suite_value)
      throw core::Error(source, field,
                        "expected " + std::to_string(suite_value) + " for suite " + spec.suite +
                            ", the file says " + std::to_string(file_value));
  };
  check("observation_dim", spec.observation_dim, s.observation_dim);
  check("action_dim", spec.action_dim, s.action_dim);
  check("feature_dim", spec.feature_dim, s.feature_dim);
  check("task_param_dim", spec.task_param_dim, s.task_param_dim);
  return out;
}

}  // namespace itorl::envs
