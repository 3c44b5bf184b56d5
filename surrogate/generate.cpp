#include "surrogate/generate.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "modeling/body/build_mesh.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"

namespace sartor::surrogate {

using namespace sartor::modeling;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

std::vector<std::string> check_inputs(const Surrogate& s, const std::map<std::string, double>& given,
                                      const GenerateOptions& opts) {
  const Catalogue& cat = builtin_catalogue();
  if (given.empty()) throw InvalidInputError("no measurements given; a body needs at least one");
  for (const auto& [name, value] : given) {
    const int j = cat.find(name);
    if (j < 0) throw InvalidInputError(fmt::format("{}: not a catalogue measurement (see `sartor catalogue`)", name));
    const auto& spec = cat.measurements[std::size_t(j)];
    if (!std::isfinite(value)) throw InvalidInputError(fmt::format("{}: {} is not a finite number", name, value));
    if (spec.kind != MeasurementKind::angle && value <= 0)
      throw InvalidInputError(fmt::format("{}: {} {} is impossible; a length must be positive", name, value, spec.unit));
    if (!std::isfinite(s.residual_sd(j)))
      throw InvalidInputError(fmt::format("{}: the {} surrogate has no model of this measurement", name,
                                          to_string(s.sex())));
  }
  std::vector<std::string> findings;
  for (const char* waist : {"waist_girth", "omphalion_waist_girth"}) {
    const auto w = given.find(waist), h = given.find("hip_girth");
    if (w != given.end() && h != given.end() && w->second > opts.max_waist_to_hip * h->second)
      findings.push_back(fmt::format("{} {:.0f} mm is more than {} x hip_girth {:.0f} mm", waist, w->second,
                                     opts.max_waist_to_hip, h->second));
  }
  const double d = s.input_mahalanobis(given);
  const double limit = std::sqrt(equivalent_radius2(int(given.size()), opts.max_sigma));
  if (d > limit)
    findings.push_back(fmt::format(
        "the measurements lie {:.1f} sd from the {} population (Mahalanobis over {} inputs; the limit "
        "for {} sd is {:.1f})",
        d, to_string(s.sex()), given.size(), opts.max_sigma, limit));
  if (!findings.empty() && !opts.force) {
    std::string msg = "implausible measurements: " + findings.front();
    for (std::size_t i = 1; i < findings.size(); ++i) msg += "; " + findings[i];
    throw InvalidInputError(msg + " (force to generate anyway)");
  }
  return findings;
}

GenerateResult generate(const Surrogate& s, const std::map<std::string, double>& given,
                        const GenerateOptions& opts) {
  if (!(opts.tolerance_mm > 0)) throw InvalidInputError("Violated constraint: GenerateOptions::tolerance_mm > 0");
  if (opts.max_iterations < 1) throw InvalidInputError("Violated constraint: GenerateOptions::max_iterations >= 1");
  const auto start = std::chrono::steady_clock::now();
  const Catalogue& cat = builtin_catalogue();
  GenerateResult r;
  r.warnings = check_inputs(s, given, opts);
  r.input_mahalanobis = s.input_mahalanobis(given);
  r.input_limit = std::sqrt(equivalent_radius2(int(given.size()), opts.max_sigma));

  // The conditional prediction, with each input's honest uncertainty: its
  // intervals are the ones reported for the measurements not given.
  const Prediction first = s.predict(given);
  Eigen::VectorXd u = first.coefficients;
  PredictOptions refine;
  // Pin the inputs far tighter than the tolerance; the prior still decides
  // everything they leave free.
  refine.fixed_sd_mm = 0.02 * opts.tolerance_mm;
  const double aim = 0.5 * opts.tolerance_mm;
  // Per input: the mesh's sensitivity relative to the forward model's (a secant
  // estimate along the steps taken; 1 until there is a step). Where the mesh moves
  // more or less than the model says, the next target is scaled to match, so the
  // rounds neither oscillate nor crawl. A round that ends worse than the best so
  // far steps back halfway towards the best (a few measurements, bust girth above
  // all, respond unevenly where the measuring level jumps).
  std::map<std::string, double> gain, last_measured, last_forward;
  for (const auto& [name, value] : given) gain[name] = 1;
  struct Best {
    Eigen::VectorXd u;
    FeatureModel model;
    BodyMeasurement measured;
    double error = std::numeric_limits<double>::infinity();
    std::string worst;
  } best;
  int backtracks = 0;
  for (;;) {
    FeatureModel model = s.model_of(u);
    try {
      validate_model(builtin_topology(), model);
    } catch (const InvalidInputError& e) {
      if (best.u.size() == 0) throw SolverError(std::string("the generated shape degenerated: ") + e.what());
      u = best.u + 0.5 * (u - best.u);  // too far: back towards the best body
      if (++backtracks > 4 || ++r.iterations >= opts.max_iterations) break;
      continue;
    }
    ++r.iterations;
    BodyMeasurement measured = measure_rings(evaluate_rings(model));
    const Eigen::VectorXd f = s.forward(u);
    double err = 0;
    std::string worst;
    for (const auto& [name, value] : given) {
      const double got = measured.values.values[std::size_t(cat.index(name))];
      if (!std::isfinite(got)) throw SolverError(fmt::format("{} could not be measured on the generated body", name));
      if (std::abs(got - value) > err) err = std::abs(got - value), worst = name;
    }
    if (err < best.error) {
      best = {u, std::move(model), std::move(measured), err, worst};
      backtracks = 0;
    } else if (r.iterations < opts.max_iterations && ++backtracks <= 4) {
      u = best.u + 0.5 * (u - best.u);
      for (auto& [name, g] : gain) g = 1;
      last_measured.clear();
      continue;
    } else {
      break;
    }
    if (best.error <= aim || r.iterations >= opts.max_iterations) break;
    for (const auto& [name, value] : given) {
      const int j = cat.index(name);
      const double got = best.measured.values.values[std::size_t(j)];
      if (last_measured.count(name)) {
        const double df = f[j] - last_forward[name], dm = got - last_measured[name];
        // Only a clear, same-signed response updates the gain.
        if (std::abs(df) > 0.5 && dm / df > 0.3 && dm / df < 4) gain[name] = dm / df;
      }
      last_measured[name] = got;
      last_forward[name] = f[j];
      // The forward target that moves the mesh's value onto the input, given the
      // gain: f_j(u') + bias = t_j  with  f_j(u') = f_j(u) + (t_j - got) / gain.
      refine.bias[name] = value - f[j] - (value - got) / gain[name];
    }
    refine.start = u;
    u = s.predict(given, refine).coefficients;
  }
  // Fallback for the rare body where the forward model points the wrong way (the
  // bust girth is a maximum over a band of levels, and on some men it sits at the
  // band's top, where other sections than the bust's decide it): Gauss-Newton on
  // the mesh's own Jacobian by forward differences, under the same prior:
  // (I + w J^T J) du = w J^T (t - m) - u.
  const double h = 0.02;
  for (int round = 0; round < 4 && best.error > aim; ++round) {
    const int c = s.components(), g = int(given.size());
    Eigen::MatrixXd J(g, c);
    Eigen::VectorXd res(g);
    int k = 0;
    for (const auto& [name, value] : given) res[k++] = value - best.measured.values.values[std::size_t(cat.index(name))];
    for (int i = 0; i < c; ++i) {
      Eigen::VectorXd up = best.u;
      up[i] += h;
      const BodyMeasurement mu = measure_rings(evaluate_rings(s.model_of(up)));
      k = 0;
      for (const auto& [name, value] : given) {
        const std::size_t j = std::size_t(cat.index(name));
        J(k++, i) = (mu.values.values[j] - best.measured.values.values[j]) / h;
      }
    }
    const double w = 1 / std::pow(refine.fixed_sd_mm, 2);
    const Eigen::MatrixXd A = Eigen::MatrixXd::Identity(c, c) + w * J.transpose() * J;
    Eigen::VectorXd du = A.ldlt().solve(w * J.transpose() * res - best.u);
    bool improved = false;
    for (int halve = 0; halve < 4 && !improved; ++halve, du *= 0.5) {
      const Eigen::VectorXd cand = best.u + du;
      FeatureModel model = s.model_of(cand);
      try {
        validate_model(builtin_topology(), model);
      } catch (const InvalidInputError&) {
        continue;
      }
      ++r.iterations;
      BodyMeasurement measured = measure_rings(evaluate_rings(model));
      double err = 0;
      std::string worst;
      for (const auto& [name, value] : given) {
        const double got = measured.values.values[std::size_t(cat.index(name))];
        if (std::isfinite(got) && std::abs(got - value) > err) err = std::abs(got - value), worst = name;
        if (!std::isfinite(got)) err = std::numeric_limits<double>::infinity();
      }
      if (err < best.error) {
        best = {cand, std::move(model), std::move(measured), err, worst};
        improved = true;
      }
    }
    if (!improved) break;
  }
  u = best.u;
  r.model = std::move(best.model);
  r.measured = std::move(best.measured);
  r.max_input_error_mm = best.error;
  r.worst_input = best.worst;
  if (r.max_input_error_mm > opts.tolerance_mm) {
    const std::string msg = fmt::format("{} is {:.2f} mm from its input after {} rounds (tolerance {} mm)",
                                        r.worst_input, r.max_input_error_mm, r.iterations, opts.tolerance_mm);
    if (!opts.force) throw SolverError("cannot reproduce the measurements: " + msg);
    r.warnings.push_back(msg);
  }
  r.model.landmarks = r.measured.landmarks;
  r.shape_mahalanobis = u.norm();

  for (std::size_t j = 0; j < cat.size(); ++j) {
    GeneratedValue g;
    g.name = cat.measurements[j].name;
    g.unit = cat.measurements[j].unit;
    g.value = r.measured.values.values[j];
    const auto it = given.find(g.name);
    g.is_given = it != given.end();
    g.target = g.is_given ? it->second : kNaN;
    const double sd = first.sd[Eigen::Index(j)];
    g.lower = !g.is_given && std::isfinite(sd) && std::isfinite(g.value) ? g.value - 1.959964 * sd : kNaN;
    g.upper = !g.is_given && std::isfinite(sd) && std::isfinite(g.value) ? g.value + 1.959964 * sd : kNaN;
    r.values.push_back(g);
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

std::string GenerateResult::brief_report() const {
  return fmt::format(
      "generated in {} rounds, {:.0f} ms: inputs within {:.2f} mm (worst {}), inputs {:.1f} sd from the "
      "population (limit {:.1f}), shape {:.1f} sd{}",
      iterations, 1000 * seconds, max_input_error_mm, worst_input, input_mahalanobis, input_limit,
      shape_mahalanobis, warnings.empty() ? "" : fmt::format(", {} warning(s)", warnings.size()));
}

}  // namespace sartor::surrogate
