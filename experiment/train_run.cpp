#include "experiment/train_run.h"

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>

#include "algos/evaluator.h"
#include "algos/methods.h"
#include "algos/policy.h"
#include "algos/process_group.h"
#include "algos/run_networks.h"
#include "algos/trainer.h"
#include "core/atomic_file.h"
#include "core/config.h"
#include "core/demo_file.h"
#include "core/error.h"
#include "core/failpoint.h"
#include "core/file_lock.h"
#include "core/json_text.h"
#include "core/tfevents.h"
#include "envs/registry.h"
#include "experiment/episode_pictures.h"
#include "experiment/run_demos.h"

namespace itorl::experiment {
namespace fs = std::filesystem;

void print_evaluation(const nlohmann::json& eval) {
  for (const char* split : {"seen", "new_demo", "new_map"})
    if (eval.contains(split)) {
      const nlohmann::json& e = eval[split];
      // How the failures ended, where the evaluation counted it (eval files before it did not);
      // counted under the env's word for a failure, which files before it was named called dead.
      const std::string failure = eval.value("failure", std::string("dead"));
      std::string failures;
      if (e.contains(failure) && e.contains("time_limit"))
        failures = "  " + std::to_string(e[failure].get<int>()) + " " + failure + ", " +
                   std::to_string(e["time_limit"].get<int>()) + " out of time";
      std::printf("  %-9s success %.3f ± %.3f  (%d episodes, mean length %.1f)%s\n", split,
                  e["success"].get<double>(), e.value("success_se", 0.0), e["episodes"].get<int>(),
                  e["length"].get<double>(), failures.c_str());
      if (e.contains("attention_at_observation"))
        std::printf(
            "  %-9s attention peaks at the observation floor's demo step %.0f %% of steps, at "
            "the nearest in features %.0f %%\n",
            "", 100 * e["attention_at_observation"].get<double>(),
            100 * e["attention_at_features"].get<double>());
    }
}

namespace {

// Method `track` (algorithm "none"): nothing to train. The run folder gets what a trained run's
// has that applies to it (config.json, demos.h5, eval/0.json and final.json), so that `itorl
// suite`, `itorl eval` and the tables treat it as any finished run.
TrainRunResult evaluate_untrained(const core::Config& config, const std::string& run, bool resume,
                                  std::shared_ptr<core::DemoSet> from_file) {
  fs::create_directories(run);
  const bool have_demos = resume && fs::exists(run + "/demos.h5");
  const auto demos = have_demos
                         ? std::make_shared<core::DemoSet>(core::read_demo_file(run + "/demos.h5"))
                         : make_run_demos(config, true, from_file);
  if (!have_demos) {
    core::write_file_atomic(run + "/config.json", config.values().dump(2) + "\n");
    core::write_demo_file(run + "/demos.h5", *demos);
  }
  const auto track = config.at("track").get<algos::TrackOptions>();
  std::printf(
      "method %s on %s: no networks, nothing learned (each step plays the action of the "
      "demo state nearest by its %s: track.match)\n",
      config.get<std::string>("method").c_str(), demos->spec.suite.c_str(), track.match.c_str());
  std::printf("demos: %zu train, %zu new_demo, %zu new_map; run folder %s\n",
              demos->indices("train").size(), demos->indices("new_demo").size(),
              demos->indices("new_map").size(), run.c_str());
  const auto suite = envs::make_suite(demos->spec, run + "/demos.h5");
  algos::TrackPolicy policy(track);
  const auto results =
      algos::evaluate(policy, *suite, *demos, config.at("eval").get<algos::EvalOptions>(),
                      config.get<int>("threads"));
  const nlohmann::json eval = algos::to_json(results, 0);
  fs::create_directories(run + "/eval");
  core::write_file_atomic(run + "/eval/0.json", eval.dump(2) + "\n");
  core::write_file_atomic(run + "/final.json", eval.dump(2) + "\n");
  std::printf("evaluated (nothing to train)\n");
  print_evaluation(eval);
  return {0, true, 0, eval};
}

// Ends the run when TrainRunOptions::on_evaluation said so.
struct StopWhenAsked : algos::TrainHook {
  bool asked = false;
  bool done(const algos::TrainStatus&) override { return asked; }
};

// At each evaluation, for TensorBoard: one fixed episode, the first demo of new_demo (else
// new_map, else seen) from eval.seed (its first episode in `itorl eval`), drawn as
// `itorl render --run` draws it: its path against the demo and its attention map.
algos::EvaluationHook tensorboard_pictures(const core::Config& config,
                                           std::shared_ptr<const core::DemoSet> demos,
                                           const std::string& run) {
  int index = -1;
  std::string split;
  for (const char* name : {"new_demo", "new_map", core::kSplitTrain}) {
    const auto in = demos->indices(name);
    if (!in.empty()) {
      index = in.front();
      split = algos::report_name(name);
      break;
    }
  }
  if (index < 0) return {};
  std::shared_ptr<const envs::TaskSuite> suite = envs::make_suite(demos->spec, run + "/demos.h5");
  const uint64_t seed = config.at("eval").get<algos::EvalOptions>().seed;
  const models::ActionBounds bounds = algos::policy_bounds(suite->spec(), config.values());
  const std::string demo_name = split + " demo 0";
  const std::string title = fs::path(run).lexically_normal().filename().string() + ": " +
                            config.get<std::string>("method") + " on " + demos->spec.suite + ", " +
                            demo_name;
  auto noted = std::make_shared<bool>(false);
  return [=](const algos::EvaluationView& view) {
    if (!view.events) return;
    const std::string picture = run + "/tb/.episode.png", attention = run + "/tb/.attention.png";
    std::error_code ec;
    try {
      const std::string at = " at " + std::to_string(view.env_steps) + " env steps";
      const EpisodeDrawing drawn = draw_episode(
          view.actor, bounds, *suite, demos->demos[static_cast<size_t>(index)], seed, title + at,
          demos->spec.suite + ", " + demo_name + at, 480, picture, attention);
      view.events->image("episode/" + split + "_0", view.env_steps, core::read_file(picture));
      if (drawn.attention)
        view.events->image("attention/" + split + "_0", view.env_steps, core::read_file(attention));
    } catch (const core::Error& e) {
      // Pictures are an aid: training goes on without them (said once).
      if (!*noted)
        std::fprintf(stderr, "itorl: note: tensorboard pictures left out: %s\n", e.what());
      *noted = true;
    }
    fs::remove(picture, ec);
    fs::remove(attention, ec);
  };
}

// Every rank was told the same config (its `threads` aside: a machine's own cores), or an Error
// names the first key where one differs from rank 0.
void check_same_config(algos::ProcessGroup& group, nlohmann::json config) {
  config.erase("threads");
  const std::vector<std::string> all = group.gather_text("config", config.dump());
  for (size_t r = 1; r < all.size(); ++r) {
    if (all[r] == all[0]) continue;
    const nlohmann::json first = nlohmann::json::parse(all[0]),
                         other = nlohmann::json::parse(all[r]);
    const nlohmann::json patch = nlohmann::json::diff(first, other);
    std::string where = "(unknown)", detail;
    if (!patch.empty()) {
      const nlohmann::json::json_pointer at(patch[0].at("path").get<std::string>());
      where = at.to_string().substr(1);
      std::replace(where.begin(), where.end(), '/', '.');
      detail = ": " + (first.contains(at) ? first.at(at).dump() : std::string("absent")) +
               " at rank 0, " + (other.contains(at) ? other.at(at).dump() : std::string("absent")) +
               " at rank " + std::to_string(r);
    }
    throw core::Error("", "ranks",
                      "rank " + std::to_string(r) +
                          " was given another config than rank 0, first at " + where + detail +
                          ": start every rank with the same command");
  }
}

}  // namespace

void check_run_folder(const std::string& run, bool resume) {
  if (!resume && fs::exists(run + "/checkpoints/latest.pt"))
    throw core::Error(
        run, "", "this run has a checkpoint: add --resume to continue it, or choose another --run");
  if (resume && !fs::exists(run + "/config.json"))
    throw core::Error(run + "/config.json", "", "missing: nothing to resume in " + run);
}

TrainRunResult train_run(core::Config config, const std::string& run,
                         const TrainRunOptions& options) {
  const bool resume = options.resume;
  check_run_folder(run, resume);
  for (const auto& [name, hook] : options.replace) algos::Trainer::check_builtin_hook(name);
  if (options.sitting_minutes && !(*options.sitting_minutes > 0))
    throw core::Error("", "--minutes", "must be positive");
  const bool own_evaluation = options.replace.count(algos::kEvaluationHook) > 0;
  if (own_evaluation && !config.get<std::string>("train.keep_best").empty())
    throw core::Error("", "train.keep_best",
                      "is " + config.get<std::string>("train.keep_best") +
                          ", but the built-in evaluation, which keeps best/, is replaced: set "
                          "train.keep_best=\"\" or keep the built-in evaluation");
  if (options.on_evaluation && own_evaluation)
    throw core::Error("", "hooks",
                      "an evaluation callback needs the built-in evaluation, which is replaced");
  if (options.on_evaluation && config.get<int>("ranks") > 1)
    throw core::Error("", "ranks",
                      "is " + std::to_string(config.get<int>("ranks")) +
                          ": an evaluation callback runs in one process (ranks=1); with ranks, "
                          "give every rank a hook of its own (TrainRunOptions::hooks)");
  // One rank of a data-parallel run, if torchrun's variables (or the launcher's) say so.
  const auto group_spec = algos::ProcessGroupSpec::from_environment();
  const int ranks = config.get<int>("ranks");
  if (group_spec && ranks != group_spec->world_size)
    throw core::Error("", "ranks",
                      "is " + std::to_string(ranks) + ", but " + group_spec->world_size_from +
                          " is " + std::to_string(group_spec->world_size) +
                          (std::string(group_spec->world_size_from).rfind("SLURM_", 0) == 0
                               ? " (srun's tasks join one run; ITORL_SLURM=0 makes each a run of "
                                 "its own)"
                               : ""));
  const bool untrained = algos::method(config.get<std::string>("method")).algorithm == "none";
  if (untrained && (!options.hooks.empty() || !options.replace.empty()))
    throw core::Error("", "method",
                      "is " + config.get<std::string>("method") +
                          ", which trains nothing: there is no training loop for hooks to join");
  // Ranks to start here, refused before anything is read or written if they cannot be.
  const bool launch = !group_spec && ranks > 1 && !untrained;
  if (launch && !options.launch_ranks)
    throw core::Error("", "ranks",
                      "is " + std::to_string(ranks) +
                          ": this process is not one of a group of ranks (no RANK and "
                          "WORLD_SIZE), and nothing was given to start them: start it with "
                          "`itorl train --ranks N`, or as N processes under torchrun");
  if (launch && (!options.hooks.empty() || !options.replace.empty()))
    throw core::Error("", "ranks",
                      "is " + std::to_string(ranks) +
                          ": the ranks started here are `itorl train` processes, without this "
                          "caller's hooks. Start the ranks yourself (torchrun, each process "
                          "calling train_run with its hooks), or train with ranks=1");
  // A demo file is read now, and the config made to describe it, before anything is written.
  std::shared_ptr<core::DemoSet> from_file;
  if (!resume && !config.get<std::string>("demos").empty()) {
    const auto file = config.get<std::string>("demos");
    from_file = std::make_shared<core::DemoSet>(core::read_demo_file(file));
    // Said once: by rank 0, or by a run of one process (not by the launcher of ranks).
    const bool show = group_spec ? group_spec->rank == 0 : ranks == 1;
    take_from_demo_file(config, *from_file, file, show);
    // The networks for the file's dimensions (check_config could not know them).
    algos::check_networks(config.values(), from_file->spec.observation_dim,
                          from_file->spec.action_dim, from_file->spec.task_param_dim,
                          from_file->spec.feature_dim);
  }
  // One process per run folder: a second `itorl train` on it is refused. The launcher of ranks
  // started here holds it for its ranks; a rank 0 started otherwise (torchrun) holds it itself.
  std::optional<core::FileLock> lock;
  if (!group_spec || (group_spec->rank == 0 && !std::getenv("ITORL_STORE_HOSTED"))) {
    fs::create_directories(run);
    lock.emplace(run + "/.train.lock",
                 "another `itorl train` is working in this run folder (it holds .train.lock): "
                 "wait for it, or stop it (Ctrl-C writes a checkpoint) and continue with --resume");
    int removed = 0;  // what a SIGKILLed sitting was writing
    for (const char* sub : {"", "/checkpoints", "/eval", "/plots"})
      removed += core::remove_orphaned_temporaries(run + sub);
    if (removed > 0)
      std::fprintf(stderr, "itorl: removed %d temporary file(s) a killed sitting left in %s\n",
                   removed, run.c_str());
  }
  if (untrained) {
    if (group_spec && group_spec->rank > 0) return {};  // one process evaluates
    TrainRunResult result = evaluate_untrained(config, run, resume, from_file);
    if (options.on_evaluation && !result.evaluation.empty())
      options.on_evaluation(result.evaluation);
    return result;
  }
  if (launch) {
    // The lock stays with this process: its ranks (ITORL_STORE_HOSTED) take none.
    return {options.launch_ranks(ranks), false, 0, nlohmann::json()};
  }
  const bool lead = !group_spec || group_spec->rank == 0;

  // The group is joined before the demos are made: a rank that makes them slower (another
  // machine) is waited for (ProcessGroup::wait_for_peers), where joining would time out.
  std::shared_ptr<algos::ProcessGroup> group;
  if (group_spec && group_spec->world_size > 1) {
    group = std::make_shared<algos::ProcessGroup>(*group_spec);
    check_same_config(*group, config.values());
  }
  fs::create_directories(run);
  // A resumed run trains on the demos it started with (its own demos.h5).
  const auto demos = resume
                         ? std::make_shared<core::DemoSet>(core::read_demo_file(run + "/demos.h5"))
                         : make_run_demos(config, lead, from_file);
  if (!resume && lead) {
    core::write_file_atomic(run + "/config.json", config.values().dump(2) + "\n");
    core::write_demo_file(run + "/demos.h5", *demos);
  }
  algos::Trainer trainer(config.values(), demos, run, group);
  for (const auto& [name, hook] : options.replace) trainer.replace_hook(name, hook);
  for (const auto& hook : options.hooks) trainer.add_hook(hook);
  if (!lead) {
    // A rank > 0: trains in step with the others and writes its checkpoint files; rank 0
    // reports and writes everything else.
    if (resume) {
      trainer.resume();
      if (trainer.finished_already(false)) return {0, true, trainer.env_steps(), {}};
    }
    if (options.sitting_minutes) trainer.limit_sitting(*options.sitting_minutes);
    const nlohmann::json eval = trainer.run();
    return {0, trainer.finished(), trainer.env_steps(), eval};
  }
  algos::EvaluationHook pictures;
  if (config.get<bool>("train.tensorboard") && !own_evaluation)
    pictures = tensorboard_pictures(config, demos, run);
  if (options.on_evaluation) {
    // The caller's function after the pictures; its false ends the run at the loop's next check.
    auto stop = std::make_shared<StopWhenAsked>();
    trainer.add_hook(stop);
    trainer.on_evaluation([pictures, stop, &options](const algos::EvaluationView& view) {
      if (pictures) pictures(view);
      if (!options.on_evaluation(view.eval)) stop->asked = true;
    });
  } else if (pictures) {
    trainer.on_evaluation(pictures);
  }
  const auto [actor_params, critic_params] = trainer.parameter_counts();
  const std::string critic_text =
      critic_params > 0 ? config.get<std::string>("critic.arch") + " critic " +
                              std::to_string(critic_params) + " parameters (x2, plus targets)"
                        : "no critic";
  std::printf("method %s on %s: %s actor %lld parameters, %s\n",
              config.get<std::string>("method").c_str(), demos->spec.suite.c_str(),
              config.get<std::string>("actor.arch").c_str(), static_cast<long long>(actor_params),
              critic_text.c_str());
  std::printf("demos: %zu train, %zu new_demo, %zu new_map; run folder %s\n",
              demos->indices("train").size(), demos->indices("new_demo").size(),
              demos->indices("new_map").size(), run.c_str());
  if (group)
    std::printf("ranks: %d (this is rank 0: %d of the %d envs, %d of the %d batch's demos)\n",
                group->size(), (config.get<int>("train.envs") + group->size() - 1) / group->size(),
                config.get<int>("train.envs"),
                (config.get<int>("replay.demos_per_batch") + group->size() - 1) / group->size(),
                config.get<int>("replay.demos_per_batch"));
  if (resume) {
    trainer.resume();
    // A finished run resumed with its own budget: nothing to do, and nothing written (another
    // metrics row and final.json would only repeat its final evaluation).
    // final.json is of this checkpoint (not of an earlier end the run was trained past).
    nlohmann::json final_eval;  // final.json, read once; null when absent or damaged
    bool final_here = false;
    if (fs::exists(run + "/final.json")) try {
        final_eval = core::read_json_file(run + "/final.json");
        final_here = final_eval.value("env_steps", int64_t{-1}) == trainer.env_steps();
      } catch (const std::exception&) {  // core::Error (not JSON), or a json::exception
        final_here = false;  // damaged: evaluated and written again, as before
      }
    if (trainer.finished_already(final_here)) {
      std::printf(
          "this run finished at %lld env steps (%.1f minutes trained; final.json): nothing to "
          "train, nothing written. To train on, raise its budget: --set train.env_steps=N or "
          "--set train.max_minutes=M\n",
          static_cast<long long>(trainer.env_steps()), trainer.elapsed_seconds() / 60.0);
      print_evaluation(final_eval);
      final_eval.erase("parameters");  // the evaluation, as a run that finishes now returns it
      return {0, true, trainer.env_steps(), final_eval};
    }
    std::printf("resumed at %lld env steps, %.1f minutes trained\n",
                static_cast<long long>(trainer.env_steps()), trainer.elapsed_seconds() / 60.0);
  }
  if (options.sitting_minutes) trainer.limit_sitting(*options.sitting_minutes);
  const nlohmann::json eval = trainer.run();
  // The handlers stay: a stop request that comes once training is over (as the suite forwards
  // Ctrl-C to every run) must neither kill nor undo a finished run before final.json is written.
  if (!trainer.finished()) {
    std::printf(
        "%s at %lld env steps; checkpoint written. Continue with: itorl train --run %s "
        "--resume\n",
        algos::stop_requested().load() ? "stopped" : "sitting over",
        static_cast<long long>(trainer.env_steps()), run.c_str());
    // Not an evaluation of this checkpoint: the sitting's last, labelled with its step.
    if (!eval.empty()) {
      std::printf("this sitting's last evaluation, at %lld env steps:\n",
                  static_cast<long long>(eval.value("env_steps", int64_t{0})));
      print_evaluation(eval);
    }
    return {0, false, trainer.env_steps(), eval};
  }
  // The mark of a finished run (itorl suite skips it): the final evaluation, and the networks'
  // sizes (the paper's model-size table, App. "Experiments on Different Model Parameters", counts
  // the actor and one critic).
  nlohmann::json final_eval = eval.empty() ? nlohmann::json::object() : eval;
  if (!final_eval.contains("env_steps")) final_eval["env_steps"] = trainer.env_steps();
  final_eval["parameters"] = {
      {"actor", actor_params}, {"critic", critic_params}, {"total", actor_params + critic_params}};
  // A crash between the final checkpoint and final.json (resume writes final.json alone).
  if (core::failpoint("run.kill_before_final")) std::raise(SIGKILL);
  core::write_file_atomic(run + "/final.json", final_eval.dump(2) + "\n");
  std::printf("finished at %lld env steps\n", static_cast<long long>(trainer.env_steps()));
  print_evaluation(eval);
  return {0, true, trainer.env_steps(), eval};
}

}  // namespace itorl::experiment
