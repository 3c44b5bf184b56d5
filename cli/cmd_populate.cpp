// sartor populate --count N --db FILE [--seed S] [--points P] [--jobs J] [--sex S]
// [--direct]: sample people from the ANSUR II summary, synthesise each body, scan it
// in memory and process the scan (or with --direct store the synthesised model),
// streaming into the database.
#include <fmt/format.h>

#include <unistd.h>

#include <memory>
#include <string>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/ingest.h"
#include "db/schema.h"
#include "db/store.h"
#include "modeling/core/errors.h"
#include "modeling/scan/process_scan.h"

namespace sartor::cli {

namespace {

struct PopulateArgs {
  int count = 2000;              // people to add
  std::string db;                // database file (created when absent)
  std::uint64_t seed = 1;        // seeds sampling, posture and scans
  std::size_t points = 200'000;  // simulated scan points
  unsigned jobs = 0;             // worker threads; 0: one per core
  std::string sex = "both";      // female, male or both
  bool direct = false;           // store the synthesised model, no scan
  bool json = false;             // summary as JSON
};

void run_populate(const PopulateArgs& args) {
  auto database = db::open_store(args.db, {.create = true});
  log(fmt::format("populating {} with {} people ({}), seed {}, {}", args.db, args.count, args.sex, args.seed,
                  args.direct ? "direct (no scans)" : fmt::format("scans of ~{} points", args.points)));
  Progress progress("populate", std::size_t(args.count));
  db::PopulateOptions opts;
  opts.count = args.count;
  opts.seed = args.seed;
  opts.sex = args.sex;
  opts.points = args.points;
  opts.jobs = args.jobs;
  opts.direct = args.direct;
  opts.processor = [](const modeling::Points& points, const std::string& name) {
    return modeling::process_scan(points, {}, name);
  };
  opts.pipeline_version = std::string("sartor ") + SARTOR_VERSION + " process_scan";
  std::size_t shown = 0, done = 0;
  // Without a terminal there is no bar: a line every tenth instead.
  const bool is_tty = ::isatty(2);
  opts.on_event = [&](const db::IngestEvent& e) {
    progress.tick();
    ++done;
    if (!is_tty && args.count >= 100 && done % std::size_t(args.count / 10) == 0)
      log(fmt::format("populate: {}/{}", done, args.count));
    // One line per failure up to ten, so a broken pipeline does not flood stderr.
    if (e.status == db::IngestEvent::Status::failed && shown++ < 10) log("failed: " + e.message);
  };
  const db::IngestSummary s = db::populate(database, opts);
  const db::StoreSize size = db::store_size(database);
  const double per_s = s.seconds > 0 ? double(s.stored) / s.seconds : 0;
  if (args.json) {
    print_json({{"database", args.db}, {"requested", args.count}, {"stored", s.stored}, {"skipped", s.skipped},
                {"failed", s.failed}, {"replaced", s.replaced}, {"seconds", s.seconds}, {"bodies_per_second", per_s},
                {"mesh_bytes_per_body", s.stored ? double(s.mesh_bytes) / double(s.stored) : 0.0},
                {"database_bodies", size.bodies}, {"database_bytes", size.file_bytes}});
  } else {
    print_table({{"requested", "stored", "skipped", "refused", "replaced", "seconds", "bodies/s", "mesh KB/body", "db bodies",
                  "db MB"},
                 {{std::to_string(args.count), std::to_string(s.stored), std::to_string(s.skipped),
                   std::to_string(s.failed), std::to_string(s.replaced), cell(s.seconds, 1), cell(per_s, 2),
                   cell(s.stored ? double(s.mesh_bytes) / double(s.stored) / 1024 : 0, 1),
                   std::to_string(size.bodies), cell(double(size.file_bytes) / 1e6, 1)}}},
                false);
  }
  // Refused people are recorded with their reasons and replaced from the seed's
  // reserve: the run fails only when the database did not get the count asked for.
  if (s.failed > 0)
    log(fmt::format("{} people refused by the pipeline (recorded in {} with their reasons), {} replaced", s.failed,
                    args.db, s.replaced));
  if (s.stored + s.skipped < std::size_t(args.count))
    throw InvalidInputError(fmt::format("only {} of {} people stored or present: {} refused, the reserve ran out "
                                        "(recorded in {} with their reasons)",
                                        s.stored + s.skipped, args.count, s.failed, args.db));
}

}  // namespace

void register_populate(CLI::App& app) {
  auto args = std::make_shared<PopulateArgs>();
  auto* cmd = app.add_subcommand(
      "populate", "Fill a database with synthetic people: ANSUR II sampling, synthesis, simulated scan, processing");
  cmd->add_option("--count,-n", args->count, "People to add")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--db", args->db, "Database file (created when absent)")->required();
  cmd->add_option("--seed", args->seed, "Random seed")->capture_default_str();
  cmd->add_option("--points", args->points, "Simulated scan points per body")->capture_default_str();
  cmd->add_option("-j,--jobs", args->jobs, "Worker threads (0: one per core)")->capture_default_str();
  cmd->add_option("--sex", args->sex, "female, male or both (alternating)")
      ->check(CLI::IsMember({"female", "male", "both"}))
      ->capture_default_str();
  cmd->add_flag("--direct", args->direct, "Store the synthesised model itself (measured); no scan");
  cmd->add_flag("--json", args->json, "Summary as JSON");
  cmd->callback([args] { run_populate(*args); });
}

}  // namespace sartor::cli
