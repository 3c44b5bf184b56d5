#pragma once
/// \file The ANSUR II joint distribution per sex, as a compact summary (mean and
/// covariance of log-measurements) that sartor derives from the survey files and
/// commits in data/, and sampling of synthetic people from it.

#include <cstdint>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace sartor::modeling {

enum class Sex { female, male };

/// "female" / "male".
std::string to_string(Sex sex);
/// \throw InvalidInputError for anything but female/male (f/m accepted).
Sex parse_sex(const std::string& text);

/// One person as ANSUR II measurements: ANSUR column name to value, lengths in
/// millimetres, weight in kilograms, age in years.
struct Person {
  Sex sex = Sex::female;
  std::string id;                         ///< e.g. "synth-female-000017" or the ANSUR subjectid
  std::map<std::string, double> values;   ///< ANSUR name -> value (mm; "weightkg" in kg; "age" years)
};

/// Mean and covariance of the log of the summary's variables, for one sex.
struct SexDistribution {
  std::vector<std::string> names;  ///< ANSUR column names (plus "weightkg", "age")
  Eigen::VectorXd mean_log;        ///< mean of log(value), one per name
  Eigen::MatrixXd cov_log;         ///< covariance of log(value)
  Eigen::VectorXd min, max;        ///< observed range of each value (not log)
  int subjects = 0;                ///< rows the summary came from
};

/// The per-sex distributions with their provenance.
struct PopulationModel {
  SexDistribution female, male;
  std::string provenance;  ///< how the summary was made
  const SexDistribution& of(Sex sex) const { return sex == Sex::female ? female : male; }
};

/// \brief Read the ANSUR II CSV files of a folder (ansur2_female_train.csv,
/// ansur2_male_train.csv) as people. Weight is converted to kg.
/// \throw IoError naming the file and line on malformed input.
std::vector<Person> read_ansur(const std::filesystem::path& dir, Sex sex);

/// \brief Fit the summary (log-normal per sex) over the given ANSUR columns.
PopulationModel fit_population(const std::vector<Person>& female,
                               const std::vector<Person>& male,
                               const std::vector<std::string>& names,
                               const std::string& provenance);

/// JSON text of a summary, and back. \throw IoError on a malformed summary.
std::string population_to_json(const PopulationModel& model);
PopulationModel population_from_json(const std::string& text);

/// The summary committed with sartor (data/ansur2_population.json, compiled in).
const PopulationModel& builtin_population();

/// \brief Draw people from a sex's distribution. Draws as rare as a one-variable
/// draw beyond `max_mahalanobis` standard deviations (the chi-square tail of the
/// same probability, since a many-variable draw's squared distance averages the
/// number of variables) are redrawn, so no body is implausible.
std::vector<Person> sample_people(const PopulationModel& model, Sex sex, int count,
                                  std::uint64_t seed, double max_mahalanobis = 3.5);

}  // namespace sartor::modeling
