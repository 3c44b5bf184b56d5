// sartor population-summary --ansur DIR -o FILE: derive the per-sex log-normal
// summary of ANSUR II that sartor commits as data/ansur2_population.json.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "cli/common.h"
#include "modeling/core/errors.h"
#include "modeling/synth/population.h"

namespace sartor::cli {

namespace {

namespace fs = std::filesystem;
using namespace sartor::modeling;

struct PopulationSummaryArgs {
  std::string ansur_dir;  // folder with the two ANSUR II training CSVs
  std::string output;     // summary JSON to write, "-" for stdout
};

// Only the folder's last component goes into the provenance: the committed file
// must not carry a path of the machine it was made on.
std::string folder_label(const std::string& dir) {
  fs::path p = fs::absolute(fs::path(dir)).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  std::string label = p.filename().string();
  return label.empty() ? std::string("ansur2") : label;
}

void write_text(const std::string& output, const std::string& text) {
  if (output == "-") {
    std::cout << text;
    return;
  }
  // Write beside the target and rename, so a failed run leaves the old file whole.
  const fs::path target(output);
  const fs::path tmp = target.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(output + ": cannot write");
    out << text;
    out.close();
    if (!out) throw IoError(output + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(output + ": cannot replace the file: " + ec.message());
  }
}

void run_population_summary(const PopulationSummaryArgs& args) {
  const auto female = read_ansur(args.ansur_dir, Sex::female);
  const auto male = read_ansur(args.ansur_dir, Sex::male);
  log(fmt::format("read {} female and {} male ANSUR II subjects", female.size(), male.size()));

  // Every measurement column of the files, then weight and age last.
  std::vector<std::string> names;
  for (const auto& [name, value] : female.front().values)
    if (name != "weightkg" && name != "age") names.push_back(name);
  for (const char* extra : {"weightkg", "age"})
    if (female.front().values.count(extra)) names.emplace_back(extra);

  const std::string provenance = fmt::format(
      "Derived by `sartor population-summary --ansur {}` from the ANSUR II public files "
      "(Gordon et al. 2014, NATICK/TR-15/007), training split: {} female, {} male subjects; "
      "log-normal mean and covariance per sex.",
      folder_label(args.ansur_dir), female.size(), male.size());
  const PopulationModel model = fit_population(female, male, names, provenance);
  const std::string text = population_to_json(model);
  write_text(args.output, text);
  if (args.output != "-")
    log(fmt::format("wrote {}: {} variables per sex, {:.0f} KB", args.output, names.size(),
                    static_cast<double>(text.size()) / 1024.0));
}

}  // namespace

void register_population_summary(CLI::App& app) {
  auto args = std::make_shared<PopulationSummaryArgs>();
  auto* cmd = app.add_subcommand(
      "population-summary",
      "Fit the per-sex log-normal summary of ANSUR II (mean and covariance of log-measurements) "
      "from the survey's CSV files and write it as JSON (data/ansur2_population.json)");
  cmd->add_option("--ansur", args->ansur_dir,
                  "Folder holding ansur2_female_train.csv and ansur2_male_train.csv")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--output", args->output, "Summary JSON to write ('-' for stdout)")
      ->required();
  cmd->callback([args] { run_population_summary(*args); });
}

}  // namespace sartor::cli
