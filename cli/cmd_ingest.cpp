// sartor ingest SCAN... | DIR --db FILE [--jobs N] [--sex S] [--subject ID]: process
// scans in parallel and store each body (one transaction per scan, one writer);
// scans already stored are skipped by content, failures are recorded with their
// reason. Exit 1 when any scan failed.
#include <fmt/format.h>

#include <unistd.h>

#include <memory>
#include <string>
#include <vector>

#include "cli/common.h"
#include "cli/db_common.h"
#include "db/ingest.h"
#include "db/schema.h"
#include "modeling/core/errors.h"
#include "modeling/scan/process_scan.h"

namespace sartor::cli {

namespace {

struct IngestArgs {
  std::vector<std::string> inputs;  // scan files and folders
  std::string db;                   // database file (created when absent)
  unsigned jobs = 0;                // worker threads; 0: one per hardware thread
  std::string sex = "unknown";      // recorded for every subject
  std::string subject;              // external id (one scan only)
  double age = -1;                  // recorded for every subject when >= 0
  bool json = false;                // summary as JSON
};

void run_ingest(const IngestArgs& args) {
  const auto files = db::collect_scan_files(args.inputs);
  auto database = db::open_store(args.db, {.create = true});
  log(fmt::format("ingesting {} scan{} into {}", files.size(), files.size() == 1 ? "" : "s", args.db));
  Progress progress("ingest", files.size());
  db::IngestOptions opts;
  opts.jobs = args.jobs;
  opts.sex = args.sex;
  opts.subject = args.subject;
  if (args.age >= 0) opts.age = args.age;
  opts.pipeline_version = std::string("sartor ") + SARTOR_VERSION + " process_scan";
  std::size_t done = 0;
  // Without a terminal there is no bar: a line every tenth instead.
  const bool is_tty = ::isatty(2);
  opts.on_event = [&](const db::IngestEvent& e) {
    progress.tick();
    ++done;
    if (!is_tty && files.size() >= 100 && done % (files.size() / 10) == 0)
      log(fmt::format("ingest: {}/{}", done, files.size()));
    if (e.status == db::IngestEvent::Status::failed) log(fmt::format("failed: {}: {}", e.name, e.message));
  };
  const db::IngestSummary s = db::ingest_scans(
      database, files,
      [](const modeling::Points& points, const std::string& name) { return modeling::process_scan(points, {}, name); },
      opts);
  if (args.json) {
    nlohmann::json failures = nlohmann::json::array();
    for (const auto& f : s.failures) failures.push_back({{"scan", f.name}, {"error", f.message}, {"recorded", f.recorded}});
    print_json({{"database", args.db}, {"scans", files.size()}, {"stored", s.stored}, {"skipped", s.skipped},
                {"failed", s.failed}, {"failures", failures}, {"mesh_bytes", s.mesh_bytes}, {"seconds", s.seconds}});
  } else {
    print_table({{"scans", "stored", "skipped", "failed", "seconds"},
                 {{std::to_string(files.size()), std::to_string(s.stored), std::to_string(s.skipped),
                   std::to_string(s.failed), cell(s.seconds, 2)}}},
                false);
  }
  if (s.failed > 0)
    throw InvalidInputError(fmt::format("{} of {} scans failed (recorded in {} with their reasons)", s.failed,
                                        files.size(), args.db));
}

}  // namespace

void register_ingest(CLI::App& app) {
  auto args = std::make_shared<IngestArgs>();
  auto* cmd = app.add_subcommand("ingest", "Process body scans and store them in a database");
  cmd->add_option("scans", args->inputs, "Scan files or folders of scans")->required();
  cmd->add_option("--db", args->db, "Database file (created when absent)")->required();
  cmd->add_option("-j,--jobs", args->jobs, "Worker threads (0: one per core)")->capture_default_str();
  cmd->add_option("--sex", args->sex, "Sex recorded for every subject")
      ->check(CLI::IsMember({"female", "male", "unknown"}))
      ->capture_default_str();
  cmd->add_option("--subject", args->subject, "External subject id (one scan only; default: the file name)");
  cmd->add_option("--age", args->age, "Age in years recorded for every subject")->check(CLI::Range(0.0, 150.0));
  cmd->add_flag("--json", args->json, "Summary as JSON");
  cmd->callback([args] { run_ingest(*args); });
}

}  // namespace sartor::cli
