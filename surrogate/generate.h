#pragma once
/// \file Made-to-measure generation: a body from a tailor's tape measurements.
///
///     const Surrogate& s = ...;   // read_surrogates("surrogate.json"), the right sex
///     GenerateResult r = generate(s, {{"stature", 1650}, {"bust_girth", 920},
///                                     {"waist_girth", 740}, {"hip_girth", 1000}});
///     write_mesh("body.glb", build_mesh(r.model));
///
/// The surrogate predicts the shape coefficients; the body is built and measured;
/// then the coefficients are refined with Ceres under the Mahalanobis prior
/// (minimising |u|^2 with every given measurement pinned, the forward model
/// corrected each round by what the mesh actually measures) until every given
/// measurement, measured on the body, is within the tolerance of its input. The
/// measurements not given keep the population's conditional expectation and come
/// with 95% prediction intervals.

#include <map>
#include <string>
#include <vector>

#include "modeling/body/measure.h"
#include "modeling/core/feature_model.h"
#include "surrogate/surrogate.h"

namespace sartor::surrogate {

/// Options of generate.
struct GenerateOptions {
  double tolerance_mm = 1.0;     ///< every given measurement this close on the body
  int max_iterations = 12;       ///< build-measure-refine rounds
  bool force = false;            ///< warn instead of refusing implausible inputs or a
                                 ///< missed tolerance
  double max_sigma = 4;          ///< inputs farther from the population than a one-variable
                                 ///< value beyond this many sd (Mahalanobis) are implausible
  double max_waist_to_hip = 2;   ///< a waist girth above this times the hip girth is implausible
};

/// One catalogue measurement of the result.
struct GeneratedValue {
  std::string name;
  std::string unit;
  double value = 0;       ///< measured on the generated body (NaN: not measurable)
  bool is_given = false;  ///< an input
  double target = 0;      ///< the input (given only)
  double lower = 0;       ///< 95% prediction interval (not given; NaN when unknown)
  double upper = 0;
};

/// A generated body with its measurements and diagnostics.
struct GenerateResult {
  modeling::FeatureModel model;             ///< with landmarks
  modeling::BodyMeasurement measured;       ///< measure(model)
  std::vector<GeneratedValue> values;       ///< catalogue order
  double max_input_error_mm = 0;            ///< largest |measured - given|
  std::string worst_input;                  ///< where it occurs
  int iterations = 0;                       ///< build-measure-refine rounds
  double input_mahalanobis = 0;             ///< of the inputs against the population, sd
  double input_limit = 0;                   ///< the radius they must stay within
  double shape_mahalanobis = 0;             ///< of the body's shape coefficients, sd
  std::vector<std::string> warnings;        ///< what force let through
  double seconds = 0;                       ///< wall time
  std::string brief_report() const;
};

/// \brief Check measurements before generating: every name in the catalogue and
/// modelled by `s`, values finite and positive (lengths; angles only finite), a
/// waist no larger than max_waist_to_hip times the hip, and the inputs within
/// max_sigma of the population (Mahalanobis, as rare as a one-variable value that
/// far out).
/// \return warnings for the implausible findings when opts.force
/// \throw InvalidInputError for the impossible always, and for the implausible
/// unless opts.force, naming the measurement and the limit.
std::vector<std::string> check_inputs(const Surrogate& s, const std::map<std::string, double>& given,
                                      const GenerateOptions& opts = {});

/// \brief Generate a body. \throw InvalidInputError as check_inputs; SolverError
/// when the given measurements cannot be met within the tolerance (unless
/// opts.force, which warns) or the shape degenerates.
GenerateResult generate(const Surrogate& s, const std::map<std::string, double>& given,
                        const GenerateOptions& opts = {});

}  // namespace sartor::surrogate
