#pragma once
/// \file Measurement files: sartor's own JSON (values by catalogue name, with the
/// landmarks and levels they were taken at), and the individual-measurement files
/// of pattern-making programs, written and read through the catalogue's aliases:
/// Seamly2D .smis and Valentina .vit (XML, <m name="bust_circ" value="..."/>) and
/// FreeSewing JSON (millimetres).
///
///     write_smis("body.smis", measure(model).values, {.given_name = "synth-0001"});
///     std::map<std::string, double> tape = read_smis("body.smis");  // {"bust_girth": 912.4, ...}
///
/// Readers return catalogue names and millimetres (degrees for angles). Names
/// the catalogue does not know (and Seamly2D's custom "@..." measurements) are
/// skipped; a value of 0 in a Seamly2D/Valentina file means "not taken" there
/// and is skipped too.

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"

namespace sartor::modeling {

/// \brief A body's measurements as JSON:
///
///     {"catalogue_version": 1,
///      "measurements": {"bust_girth": {"value": 912.4, "unit": "mm"}, ...},
///      "landmarks": {"cervicale": [x, y, z], ...},
///      "levels": {"waist": 1043.2, ...}}
///
/// A measurement that could not be taken (NaN) has "value": null.
/// \pre m.values has one value per entry of `catalogue`
nlohmann::json measurements_to_json(const BodyMeasurement& m,
                                    const Catalogue& catalogue = builtin_catalogue());

/// \brief The values of a document written by measurements_to_json (or any object
/// with such a "measurements" member), by catalogue name; null values are skipped.
/// \param source_name names the document in error messages
/// \throw InvalidInputError naming `source_name` for an unknown measurement, a
/// unit other than the catalogue's, or a value that is not a finite number.
std::map<std::string, double> measurement_values_from_json(
    const nlohmann::json& doc, const std::string& source_name,
    const Catalogue& catalogue = builtin_catalogue());

/// Options of the pattern-program writers.
struct MeasurementFileOptions {
  /// Unit of a Seamly2D/Valentina file: "mm", "cm" or "inch" (ignored for
  /// FreeSewing, which always stores millimetres).
  std::string unit = "mm";
  std::string given_name{};       ///< the person's name or id ("" to leave it empty)
  std::string gender = "unknown"; ///< "unknown", "male" or "female"
  std::string notes{};            ///< free text stored with the measurements
};

/// \brief Seamly2D individual measurements (.smis, format 0.3.4): every catalogue
/// value with a Seamly2D alias, finite and positive, in `opts.unit`.
/// \throw InvalidInputError for an unknown unit or gender.
std::string measurements_to_smis(const Measurements& m, const MeasurementFileOptions& opts = {},
                                 const Catalogue& catalogue = builtin_catalogue());
/// \brief The same as a Valentina individual measurement file (.vit, format 0.3.3).
std::string measurements_to_vit(const Measurements& m, const MeasurementFileOptions& opts = {},
                                const Catalogue& catalogue = builtin_catalogue());
/// \brief FreeSewing measurements (JSON, millimetres) by FreeSewing name:
/// {"name": ..., "units": "metric", "measies": {"chest": 912.4, ...}}. FreeSewing's
/// angle measurements (shoulderSlope, in degrees) are written only from a catalogue
/// entry in degrees.
std::string measurements_to_freesewing(const Measurements& m,
                                       const MeasurementFileOptions& opts = {},
                                       const Catalogue& catalogue = builtin_catalogue());

/// \brief Write the files above (through `path`.tmp and a rename).
/// \throw IoError when the file cannot be written.
void write_smis(const std::filesystem::path& path, const Measurements& m,
                const MeasurementFileOptions& opts = {});
void write_vit(const std::filesystem::path& path, const Measurements& m,
               const MeasurementFileOptions& opts = {});
void write_freesewing(const std::filesystem::path& path, const Measurements& m,
                      const MeasurementFileOptions& opts = {});

/// \brief Parse a Seamly2D (<smis>) or Valentina (<vit>) individual measurement file.
/// \param source_name names the text in error messages
/// \return catalogue name -> millimetres (degrees for angles)
/// \throw InvalidInputError naming `source_name` and the problem: not XML, another
/// root (a multisize table <smms>/<vst> included), no or an unknown <unit>, no
/// <body-measurements>, an <m> without name or value, a catalogue measurement given
/// twice, as a formula, or as a negative or non-finite number.
std::map<std::string, double> parse_seamly_measurements(const std::string& text,
                                                        const std::string& source_name,
                                                        const Catalogue& catalogue = builtin_catalogue());

/// \brief Parse FreeSewing measurements: an object with "measies" (FreeSewing 3) or
/// "measurements", or a flat object of name -> millimetres.
/// \throw InvalidInputError naming `source_name` for malformed JSON, a catalogue
/// measurement that is not a positive finite number.
std::map<std::string, double> parse_freesewing_measurements(
    const std::string& text, const std::string& source_name,
    const Catalogue& catalogue = builtin_catalogue());

/// \brief Read a .smis file (the root must be <smis>).
/// \throw IoError when the file cannot be read; InvalidInputError as
/// parse_seamly_measurements, naming the file.
std::map<std::string, double> read_smis(const std::filesystem::path& path);
/// \brief Read a .vit file (the root must be <vit>).
std::map<std::string, double> read_vit(const std::filesystem::path& path);
/// \brief Read a FreeSewing JSON file.
std::map<std::string, double> read_freesewing(const std::filesystem::path& path);

/// \brief Read tape measurements from any of the formats above, chosen by content:
/// <smis>/<vit> XML, a sartor measurements JSON (a "measurements" object of
/// {"value", "unit"} entries), or FreeSewing JSON.
/// \throw IoError when the file cannot be read; InvalidInputError naming the file
/// when it is none of these or is malformed.
std::map<std::string, double> read_measurement_file(const std::filesystem::path& path);

}  // namespace sartor::modeling
