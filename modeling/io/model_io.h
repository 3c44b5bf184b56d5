#pragma once
/// \file Feature-model files: a FeatureModel as JSON, tied to its topology's name
/// and version, with sections by name.
///
///     write_model("body.model.json", model);
///     FeatureModel back = read_model("body.model.json");  // equal to `model`, bit for bit
///
/// The document:
///
///     {"format": "sartor-feature-model",
///      "topology": {"name": "sartor-body", "version": 1},
///      "sections": {"crotch": {"centre": [x, y, z], "normal": [x, y, z],
///                              "reference": [x, y, z], "radii": [r0, ..., rK-1],
///                              "tension": t}, ...},
///      "landmarks": {"cervicale": [x, y, z], ...}}
///
/// Positions and radii are millimetres; numbers are written with the shortest
/// text that reads back as the same double, so a round trip is exact.

#include <filesystem>
#include <string>

#include "modeling/core/feature_model.h"
#include "modeling/core/topology.h"

namespace sartor::modeling {

/// \brief A model as JSON text (pretty-printed, sections in topology order).
/// \pre model.topology_version == topology.version
/// \throw InvalidInputError when the model fails validate_model or its topology
/// version is not `topology`'s (a file must never hold a model it cannot read back).
std::string model_to_json(const FeatureModel& model,
                          const Topology& topology = builtin_topology());

/// \brief Parse a model written by model_to_json.
/// \param source_name names the text in error messages (usually its file)
/// \throw InvalidInputError naming `source_name` and the problem: not JSON, a
/// topology name or version other than `topology`'s, an unknown, missing or
/// malformed section or field, the wrong number of radii, a non-finite number, or
/// a model that fails validate_model.
FeatureModel model_from_json(const std::string& text, const std::string& source_name,
                             const Topology& topology = builtin_topology());

/// \brief Write a model file (through `path`.tmp and a rename).
/// \throw IoError when the file cannot be written; InvalidInputError as model_to_json.
void write_model(const std::filesystem::path& path, const FeatureModel& model,
                 const Topology& topology = builtin_topology());

/// \brief Read a model file.
/// \throw IoError when the file is missing or unreadable; InvalidInputError as
/// model_from_json, naming the file.
FeatureModel read_model(const std::filesystem::path& path,
                        const Topology& topology = builtin_topology());

}  // namespace sartor::modeling
