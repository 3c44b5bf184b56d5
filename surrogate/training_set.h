#pragma once
/// \file The bodies a surrogate learns from: per subject its sex, feature model and
/// catalogue measurements. A training set comes from a database (the integrator's
/// `--db`), from model files written by `sartor synth`, or is synthesised from
/// ANSUR II rows (with an optional on-disk cache, since synthesis is the slow part).
///
///     auto people = modeling::read_ansur(dir, modeling::Sex::female);
///     people.resize(300);
///     TrainingSet set = synthesize_training_set(people, {.threads = 2, .cache_dir = "cache"});

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "modeling/body/measure.h"
#include "modeling/core/feature_model.h"
#include "modeling/synth/population.h"

namespace sartor::surrogate {

/// One subject of a training set.
struct TrainingBody {
  modeling::Sex sex = modeling::Sex::female;
  std::string id;                      ///< subject id, unique in the set (folds split by it)
  modeling::FeatureModel model;        ///< the body
  modeling::Measurements measurements; ///< its catalogue measurements (mm), measure(model)
};

using TrainingSet = std::vector<TrainingBody>;

/// Options of synthesize_training_set.
struct SynthesizeSetOptions {
  unsigned threads = 0;                ///< worker threads; 0: one per hardware thread
  std::filesystem::path cache_dir{};   ///< "" for none; else <sex>-<id>.model.json per body,
                                       ///< read back instead of synthesising again
  std::function<void()> on_body{};     ///< called after each body (from worker threads)
};

/// \brief Synthesise one body per person (modeling::synthesize_body) in parallel and
/// measure it. Bodies come back in the order of `people`.
/// \throw InvalidInputError naming the person whose synthesis failed; IoError when
/// the cache cannot be written.
TrainingSet synthesize_training_set(const std::vector<modeling::Person>& people,
                                    const SynthesizeSetOptions& opts = {});

/// \brief Read the bodies of a folder written by `sartor synth`: every
/// `<id>.model.json`, with its sex from the `<id>.json` beside it (a model without one
/// is an error). Measurements are taken on the model, not read, so they always
/// match it. With `sex`, only bodies of that sex.
/// \throw IoError for a missing folder; InvalidInputError naming the file for a
/// malformed model or companion.
TrainingSet read_training_models(const std::filesystem::path& dir,
                                 std::optional<modeling::Sex> sex = std::nullopt);

/// The bodies of one sex.
TrainingSet of_sex(const TrainingSet& set, modeling::Sex sex);

}  // namespace sartor::surrogate
