#pragma once
/// \file The measurement catalogue (schema/measurements.json): every measurement
/// once, with its kind, definition, unit, ISO 20685-1 allowance and its names in
/// ANSUR II, Seamly2D and FreeSewing. Measuring, database columns, CLI flags,
/// exports and the surrogate's inputs all read it.

#include <optional>
#include <string>
#include <vector>

namespace sartor::modeling {

enum class MeasurementKind { height, girth, breadth, depth, length, angle };

/// One catalogue entry.
struct MeasurementSpec {
  std::string name;        ///< ISO 8559-1 style, snake_case ("bust_girth")
  MeasurementKind kind = MeasurementKind::height;
  std::string unit;        ///< "mm" or "deg"
  std::string definition;  ///< how it is taken, in words
  std::string ansur;       ///< ANSUR II column ("" when none)
  bool ansur_counterpart = false;  ///< the ANSUR column is taken the same way
  std::string seamly2d;    ///< Seamly2D / Valentina name ("" when none)
  std::string freesewing;  ///< FreeSewing name ("" when none)
  bool wcy_table2 = false; ///< one of Wang-Chang-Yuen's Table 2 dimensions
  double iso_allowance = 0;///< ISO 20685-1 allowance, mm (0 when none)

  /// The CLI flag for it: "--bust-girth".
  std::string flag() const;
};

/// The catalogue.
struct Catalogue {
  int version = 0;
  std::vector<MeasurementSpec> measurements;

  /// Index by name, or -1.
  int find(const std::string& name) const;
  /// Index by name; \throw InvalidInputError naming the unknown measurement.
  int index(const std::string& name) const;
  /// Index of the entry whose ANSUR, Seamly2D or FreeSewing alias is `alias`, or -1.
  int find_alias(const std::string& alias) const;
  std::size_t size() const { return measurements.size(); }
};

std::string to_string(MeasurementKind kind);

/// \brief Parse a catalogue from JSON text. \throw InvalidInputError when malformed.
Catalogue parse_catalogue(const std::string& json_text);

/// The catalogue compiled into sartor (schema/measurements.json); parsed once.
const Catalogue& builtin_catalogue();

}  // namespace sartor::modeling
