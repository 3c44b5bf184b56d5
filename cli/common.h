#pragma once
/// \file What every subcommand shares: output on stdout (table or --json), logs and
/// progress on stderr, and the registration of subcommands.

#include <CLI/CLI.hpp>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

namespace sartor::cli {

/// Each subcommand lives in its own cli/cmd_*.cpp and registers itself here.
void register_catalogue(CLI::App& app);
void register_synth(CLI::App& app);
void register_scan_sim(CLI::App& app);
void register_export(CLI::App& app);
void register_population_summary(CLI::App& app);
void register_measure(CLI::App& app);
void register_train(CLI::App& app);
void register_generate(CLI::App& app);
void register_database(CLI::App& app);  // ingest, populate and the queries (cli/db_common.h)
void register_garment(CLI::App& app);
void register_view(CLI::App& app);
void register_report(CLI::App& app);

/// Write a JSON document to stdout (pretty, one trailing newline).
void print_json(const nlohmann::json& doc);

/// A log line on stderr ("sartor: ..."), unless --quiet.
void log(const std::string& line);

/// Set by the top-level --quiet flag.
extern bool g_quiet;

/// A progress bar on stderr when it is a terminal; silent otherwise.
class Progress {
 public:
  Progress(std::string label, std::size_t total);
  ~Progress();
  /// Advance by `n` items (thread-safe).
  void tick(std::size_t n = 1);

 private:
  void draw();
  std::string label_;
  std::size_t total_, done_ = 0;
  bool is_tty_;
  double last_draw_ = -1;
};

}  // namespace sartor::cli
