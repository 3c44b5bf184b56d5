// sartor train (--from-ansur N | --from-models DIR) [--sex female|male] -o FILE: train
// the measurement-to-body surrogate per sex, with its k-fold cross-validation
// report, and write it as JSON.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <thread>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli/common.h"
#include "db/schema.h"
#include "db/store.h"
#include "modeling/core/errors.h"
#include "modeling/synth/population.h"
#include "surrogate/surrogate.h"
#include "surrogate/training_set.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;
using namespace sartor::surrogate;

struct TrainArgs {
  int from_ansur = 0;                     // ANSUR II rows per sex to synthesise
  std::string from_models;                // folder written by `sartor synth`
  std::string db;                         // database: train on its bodies, store the result
  std::string ansur = "../shared/data/ansur2";  // folder of the ANSUR II CSVs
  std::string cache;                      // cache folder for synthesised bodies
  std::string sex;                        // "" for both
  std::string output;                     // surrogate JSON file
  int folds = 5;                          // cross-validation folds
  unsigned jobs = 0;                      // worker threads; 0: one per hardware thread
  bool json = false;                      // summary on stdout
};

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void run_train(const TrainArgs& args) {
  if (int(args.from_ansur > 0) + int(!args.from_models.empty()) + int(!args.db.empty()) != 1)
    throw InvalidInputError("give exactly one of --from-ansur N, --from-models DIR and --db FILE");
  if (args.output.empty() && args.db.empty()) throw InvalidInputError("give -o FILE (or --db FILE to store it there)");
  if (args.from_ansur < 0) throw InvalidInputError("--from-ansur must be at least 1");
  if (args.folds < 0 || args.folds == 1) throw InvalidInputError("--folds must be 0 (none) or at least 2");
  const std::optional<Sex> sex = args.sex.empty() ? std::nullopt : std::optional<Sex>(parse_sex(args.sex));
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned jobs = args.jobs == 0 ? hw : args.jobs;
  // Fail on an unwritable output before the slow part.
  if (!args.output.empty()) {
    const fs::path out_dir = fs::absolute(fs::path(args.output)).parent_path();
    if (!fs::is_directory(out_dir))
      throw IoError(fmt::format("{}: the folder {} does not exist", args.output, out_dir.string()));
  }

  const auto t0 = std::chrono::steady_clock::now();
  TrainingSet set;
  if (args.from_ansur > 0) {
    std::vector<Person> people;
    for (Sex s : {Sex::female, Sex::male}) {
      if (sex && s != *sex) continue;
      std::vector<Person> rows = read_ansur(args.ansur, s);
      if (int(rows.size()) > args.from_ansur) rows.resize(std::size_t(args.from_ansur));
      people.insert(people.end(), rows.begin(), rows.end());
    }
    log(fmt::format("synthesising {} bodies from ANSUR II rows in {} with {} threads{}", people.size(),
                    args.ansur, jobs, args.cache.empty() ? "" : ", cache " + args.cache));
    Progress progress("synth", people.size());
    set = synthesize_training_set(people, {.threads = jobs,
                                           .cache_dir = args.cache,
                                           .on_body = [&progress] { progress.tick(); }});
    log(fmt::format("synthesised {} bodies in {:.1f} s wall", set.size(), since(t0)));
  } else if (!args.db.empty()) {
    // The stored bodies: their feature models and measurements.
    db::Database store = db::open_store(args.db);
    db::BodyFilter filter;
    if (sex) filter.sex = to_string(*sex);
    const auto bodies = db::list_bodies(store, filter);
    Progress progress("load", bodies.size());
    for (const auto& b : bodies) {
      progress.tick();
      if (b.subject.sex != "female" && b.subject.sex != "male") continue;
      const db::StoredBody body = db::load_body(store, b.id);
      set.push_back({parse_sex(body.subject.sex), fmt::format("{}", body.id), body.model, body.measurements});
    }
    log(fmt::format("read {} bodies of known sex from {} in {:.1f} s", set.size(), args.db, since(t0)));
  } else {
    set = read_training_models(args.from_models, sex);
    log(fmt::format("read {} bodies from {} in {:.1f} s", set.size(), args.from_models, since(t0)));
  }

  TrainOptions opts;
  opts.folds = args.folds;
  opts.threads = jobs;
  const auto t1 = std::chrono::steady_clock::now();
  const std::vector<TrainResult> results = train_sexes(set, sex, opts);
  const double train_seconds = since(t1);
  std::vector<Surrogate> models;
  for (const auto& r : results) {
    log(r.brief_report());
    models.push_back(r.surrogate);
  }
  if (!args.output.empty()) write_surrogates(args.output, models);
  std::vector<std::int64_t> stored;
  if (!args.db.empty()) {
    db::Database store = db::open_store(args.db);
    for (const auto& m : models)
      stored.push_back(db::put_surrogate(store, to_string(m.sex()), surrogates_to_json({m}).dump(),
                                         m.cv_report().dump()));
  }
  log(fmt::format("trained in {:.1f} s; {}", train_seconds,
                  args.db.empty() ? "wrote " + args.output
                                  : fmt::format("stored {} surrogate(s) in {}", stored.size(), args.db)));

  if (args.json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& r : results) {
      const Surrogate& s = r.surrogate;
      list.push_back({{"sex", to_string(s.sex())},
                      {"bodies", s.training_bodies()},
                      {"components", s.components()},
                      {"explained_variance", s.shape_space().explained_variance()},
                      {"seconds", r.seconds},
                      {"cv_report", s.cv_report()}});
    }
    print_json({{"output", args.output},
                {"bodies", set.size()},
                {"load_seconds", std::chrono::duration<double>(t1 - t0).count()},
                {"train_seconds", train_seconds},
                {"models", list}});
  }
}

}  // namespace

void register_train(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  auto* cmd = app.add_subcommand(
      "train",
      "Train the measurement-to-body surrogate per sex (shape space, Ceres-fitted regression, "
      "k-fold cross-validation) and write it as JSON");
  cmd->add_option("--from-ansur", args->from_ansur,
                  "Synthesise this many ANSUR II rows per sex and train on them");
  cmd->add_option("--from-models", args->from_models,
                  "Train on the bodies of a folder written by `sartor synth` (*.model.json + *.json)");
  cmd->add_option("--ansur", args->ansur, "Folder of the ANSUR II CSV files (with --from-ansur)")
      ->capture_default_str();
  cmd->add_option("--cache", args->cache,
                  "Keep synthesised bodies in this folder and reuse them (with --from-ansur)");
  cmd->add_option("--sex", args->sex, "Only this sex (default: every sex present)")
      ->check(CLI::IsMember({"female", "male"}));
  cmd->add_option("--folds", args->folds, "Cross-validation folds by subject (0: none)")
      ->capture_default_str();
  cmd->add_option("--jobs,-j", args->jobs, "Worker threads (default: one per hardware thread)");
  cmd->add_option("--db", args->db,
                  "Train on the bodies of this database and store the surrogate in it");
  cmd->add_option("-o,--output", args->output, "Surrogate file to write (JSON)");
  cmd->add_flag("--json", args->json, "Print a JSON summary with the CV reports on stdout");
  cmd->callback([args] { run_train(*args); });
}

}  // namespace sartor::cli
