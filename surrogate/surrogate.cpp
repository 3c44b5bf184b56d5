#include "surrogate/surrogate.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <thread>

#include "modeling/body/build_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"
#include "modeling/core/topology.h"
#include "modeling/io/mesh_io.h"

namespace sartor::surrogate {

using namespace sartor::modeling;
namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Frame directions are unit vectors; at a 300 mm lever (about a limb's length) a
// change of direction moves the body as much as the same number of millimetres.
constexpr double kDirectionScale = 300;
// Tension is unitless in [0, 1]; 100 mm per unit keeps it in the space without
// letting it dominate.
constexpr double kTensionScale = 100;

int feature_count(int c, int q) { return 1 + c + q * (q + 1) / 2; }

// ---- Ceres cost functions -----------------------------------------------------

// Ridge regression of one measurement on features: residuals Phi w - y (one per
// body) and sqrt(ridge) w_k for every weight but the intercept.
class RidgeRows final : public ceres::CostFunction {
 public:
  RidgeRows(const Eigen::MatrixXd& phi, const Eigen::VectorXd& y, double ridge)
      : phi_(phi), y_(y), sqrt_ridge_(std::sqrt(ridge)) {
    set_num_residuals(int(phi.rows() + phi.cols() - 1));
    mutable_parameter_block_sizes()->push_back(int(phi.cols()));
  }
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const int n = int(phi_.rows()), f = int(phi_.cols());
    Eigen::Map<const Eigen::VectorXd> w(params[0], f);
    Eigen::Map<Eigen::VectorXd> r(residuals, n + f - 1);
    r.head(n) = phi_ * w - y_;
    r.tail(f - 1) = sqrt_ridge_ * w.tail(f - 1);
    if (jacobians && jacobians[0]) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(
          jacobians[0], n + f - 1, f);
      J.setZero();
      J.topRows(n) = phi_;
      for (int k = 1; k < f; ++k) J(n + k - 1, k) = sqrt_ridge_;
    }
    return true;
  }

 private:
  const Eigen::MatrixXd& phi_;
  const Eigen::VectorXd& y_;
  double sqrt_ridge_;
};

// The conditioning objective: |u|^2 + sum_j ((f_j(u) + b_j - t_j) / s_j)^2.
class Conditioning final : public ceres::CostFunction {
 public:
  Conditioning(const Surrogate& s, std::vector<int> idx, Eigen::VectorXd target, Eigen::VectorXd sd)
      : s_(s), idx_(std::move(idx)), target_(std::move(target)), sd_(std::move(sd)) {
    set_num_residuals(s.components() + int(idx_.size()));
    mutable_parameter_block_sizes()->push_back(s.components());
  }
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const int c = s_.components(), g = int(idx_.size());
    Eigen::Map<const Eigen::VectorXd> u(params[0], c);
    const Eigen::VectorXd f = s_.forward(u);
    Eigen::Map<Eigen::VectorXd> r(residuals, c + g);
    r.head(c) = u;
    for (int i = 0; i < g; ++i) r[c + i] = (f[idx_[i]] - target_[i]) / sd_[i];
    if (jacobians && jacobians[0]) {
      const Eigen::MatrixXd J = s_.forward_jacobian(u);
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> out(
          jacobians[0], c + g, c);
      out.topRows(c).setIdentity();
      for (int i = 0; i < g; ++i) out.row(c + i) = J.row(idx_[i]) / sd_[i];
    }
    return true;
  }

 private:
  const Surrogate& s_;
  std::vector<int> idx_;
  Eigen::VectorXd target_, sd_;
};

// Ridge weights of y on phi, solved with Ceres (linear, so one step).
Eigen::VectorXd fit_ridge(const Eigen::MatrixXd& phi, const Eigen::VectorXd& y, double ridge) {
  Eigen::VectorXd w = Eigen::VectorXd::Zero(phi.cols());
  w[0] = y.mean();
  ceres::Problem::Options popts;
  popts.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(popts);
  problem.AddResidualBlock(new RidgeRows(phi, y, ridge), nullptr, w.data());
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 5;
  o.logging_type = ceres::SILENT;
  o.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  if (!summary.IsSolutionUsable() || !w.allFinite())
    throw SolverError("surrogate training: the forward regression did not solve: " +
                      summary.BriefReport());
  return w;
}

double rmse(const Eigen::VectorXd& r) { return r.size() ? std::sqrt(r.squaredNorm() / double(r.size())) : kNaN; }

// FNV-1a of a subject id: fold assignment by subject, the same on every platform.
std::uint64_t hash_id(const std::string& id) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : id) h = (h ^ ch) * 1099511628211ull;
  return h;
}

double num_or_nan(const nlohmann::json& v) { return v.is_number() ? v.get<double>() : kNaN; }

// Regularised lower incomplete gamma P(a, x) by its power series (converges for
// every x; the callers' x stays below a few hundred).
double gamma_p(double a, double x) {
  if (x <= 0) return 0;
  double term = 1.0 / a, sum = term;
  for (int n = 1; n < 100000; ++n) {
    term *= x / (a + n);
    sum += term;
    if (term < sum * 1e-16) break;
  }
  return std::min(1.0, std::exp(a * std::log(x) - x - std::lgamma(a)) * sum);
}

}  // namespace

const std::vector<std::string>& key_measurements() {
  static const std::vector<std::string> keys{
      "stature",         "bust_girth",       "waist_girth", "hip_girth",
      "neck_base_girth", "shoulder_breadth", "arm_length",  "inside_leg",
      "thigh_girth",     "upper_arm_girth",  "back_neck_to_waist"};
  return keys;
}

double equivalent_radius2(int k, double sigma) {
  if (k < 1) return 0;
  if (k == 1) return sigma * sigma;
  const double tail = std::erfc(sigma / std::sqrt(2.0));
  // Upper tail of chi-square(k) at r2 is 1 - P(k / 2, r2 / 2); bisect for `tail`.
  double lo = 0, hi = k + 20 * sigma * sigma;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (1 - gamma_p(0.5 * k, 0.5 * mid) > tail) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

// ---- Surrogate ------------------------------------------------------------------

Eigen::VectorXd Surrogate::features(const Eigen::VectorXd& u) const {
  const int c = components(), q = quad_components_;
  Eigen::VectorXd phi(feature_count(c, q));
  phi[0] = 1;
  phi.segment(1, c) = u;
  int k = 1 + c;
  for (int a = 0; a < q; ++a)
    for (int b = a; b < q; ++b) phi[k++] = u[a] * u[b];
  return phi;
}

Eigen::VectorXd Surrogate::coefficients_of(const FeatureModel& model) const {
  const Eigen::VectorXd x = model.to_vector();
  if (x.size() != scale_.size())
    throw InvalidInputError(fmt::format("a body vector of {} entries; the surrogate expects {}",
                                        x.size(), scale_.size()));
  const Eigen::VectorXd c = space_.project(x.cwiseProduct(scale_));
  return c.cwiseQuotient(space_.variances().cwiseSqrt());
}

FeatureModel Surrogate::model_of(const Eigen::VectorXd& u) const {
  const Eigen::VectorXd x =
      space_.reconstruct(u.cwiseProduct(space_.variances().cwiseSqrt())).cwiseQuotient(scale_);
  FeatureModel m = FeatureModel::from_vector(builtin_topology(), x);
  m.topology_version = topology_version_;
  return m;
}

Eigen::VectorXd Surrogate::forward(const Eigen::VectorXd& u) const {
  Eigen::VectorXd f = weights_ * features(u);
  for (int j = 0; j < f.size(); ++j)
    if (!std::isfinite(resid_sd_[j])) f[j] = kNaN;
  return f;
}

Eigen::MatrixXd Surrogate::forward_jacobian(const Eigen::VectorXd& u) const {
  const int c = components(), q = quad_components_;
  // d phi / d u: #F by #C.
  Eigen::MatrixXd dphi = Eigen::MatrixXd::Zero(feature_count(c, q), c);
  dphi.block(1, 0, c, c).setIdentity();
  int k = 1 + c;
  for (int a = 0; a < q; ++a)
    for (int b = a; b < q; ++b, ++k) {
      dphi(k, a) += u[b];
      dphi(k, b) += u[a];
    }
  Eigen::MatrixXd J = weights_ * dphi;
  for (int j = 0; j < J.rows(); ++j)
    if (!std::isfinite(resid_sd_[j])) J.row(j).setZero();
  return J;
}

Prediction Surrogate::predict(const std::map<std::string, double>& given,
                              const PredictOptions& opts) const {
  const Catalogue& cat = builtin_catalogue();
  if (given.empty()) throw InvalidInputError("no measurement given to condition the body on");
  std::vector<int> idx;
  Eigen::VectorXd target(given.size()), sd(given.size());
  for (const auto& [name, value] : given) {
    const int j = cat.index(name);
    if (!std::isfinite(value))
      throw InvalidInputError(fmt::format("{}: {} is not a finite number", name, value));
    if (!std::isfinite(resid_sd_[j]))
      throw InvalidInputError(fmt::format("{}: the surrogate has no model of this measurement", name));
    const auto b = opts.bias.find(name);
    const int i = int(idx.size());
    target[i] = value - (b == opts.bias.end() ? 0.0 : b->second);
    sd[i] = opts.fixed_sd_mm > 0 ? opts.fixed_sd_mm : std::max(resid_sd_[j], opts.min_sd_mm);
    idx.push_back(j);
  }
  Prediction p;
  p.coefficients = opts.start ? *opts.start : Eigen::VectorXd::Zero(components());
  if (p.coefficients.size() != components())
    throw InvalidInputError("PredictOptions::start has the wrong number of coefficients");

  ceres::Problem::Options popts;
  popts.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(popts);
  problem.AddResidualBlock(new Conditioning(*this, idx, target, sd), nullptr, p.coefficients.data());
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 50;
  o.function_tolerance = 1e-12;
  o.gradient_tolerance = 1e-12;
  o.parameter_tolerance = 1e-12;
  o.logging_type = ceres::SILENT;
  o.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(o, &problem, &summary);
  if (!summary.IsSolutionUsable() || !p.coefficients.allFinite())
    throw SolverError("surrogate prediction did not solve: " + summary.BriefReport());
  p.iterations = int(summary.iterations.size());

  p.values = forward(p.coefficients);
  const Eigen::MatrixXd J = forward_jacobian(p.coefficients);
  Eigen::MatrixXd info = Eigen::MatrixXd::Identity(components(), components());
  for (std::size_t i = 0; i < idx.size(); ++i)
    info += J.row(idx[i]).transpose() * J.row(idx[i]) / (sd[i] * sd[i]);
  p.covariance = info.ldlt().solve(Eigen::MatrixXd::Identity(components(), components()));
  p.sd.resize(p.values.size());
  for (int j = 0; j < p.values.size(); ++j)
    p.sd[j] = std::isfinite(resid_sd_[j])
                  ? std::sqrt((J.row(j) * p.covariance * J.row(j).transpose())(0, 0) +
                              resid_sd_[j] * resid_sd_[j])
                  : kNaN;
  p.mahalanobis = p.coefficients.norm();
  return p;
}

double Surrogate::input_mahalanobis(const std::map<std::string, double>& given) const {
  const Catalogue& cat = builtin_catalogue();
  std::vector<int> idx;
  std::vector<double> x;
  for (const auto& [name, value] : given) {
    const int j = cat.index(name);
    if (!std::isfinite(m_mean_[j])) continue;
    idx.push_back(j);
    x.push_back(value - m_mean_[j]);
  }
  if (idx.empty()) return 0;
  const int k = int(idx.size());
  Eigen::MatrixXd S(k, k);
  Eigen::VectorXd d(k);
  for (int a = 0; a < k; ++a) {
    d[a] = x[a];
    for (int b = 0; b < k; ++b) S(a, b) = m_cov_(idx[a], idx[b]);
  }
  // A tiny ridge keeps nearly collinear inputs (bust and chest) solvable.
  S.diagonal() += 1e-6 * S.diagonal().cwiseAbs() + Eigen::VectorXd::Constant(k, 1e-9);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
  return std::sqrt(std::max(0.0, d.dot(ldlt.solve(d))));
}

// ---- training -------------------------------------------------------------------

Surrogate fit_surrogate(const TrainingSet& all, Sex sex, const TrainOptions& opts) {
  if (!(opts.keep_variance > 0 && opts.keep_variance <= 1))
    throw InvalidInputError("Violated constraint: TrainOptions::keep_variance in (0, 1]");
  if (opts.quadratic_components < 0)
    throw InvalidInputError("Violated constraint: TrainOptions::quadratic_components >= 0");
  if (!(opts.ridge >= 0)) throw InvalidInputError("Violated constraint: TrainOptions::ridge >= 0");
  if (!(opts.holdout_share >= 0 && opts.holdout_share < 0.5))
    throw InvalidInputError("Violated constraint: TrainOptions::holdout_share in [0, 0.5)");
  const auto start = std::chrono::steady_clock::now();
  std::vector<const TrainingBody*> bodies;
  for (const auto& b : all)
    if (b.sex == sex) bodies.push_back(&b);
  const int n = int(bodies.size());
  if (n < 8)
    throw InvalidInputError(fmt::format("training a {} surrogate needs at least 8 bodies of that sex, got {}",
                                        to_string(sex), n));
  const Catalogue& cat = builtin_catalogue();
  const int m = int(cat.size());

  Surrogate s;
  s.sex_ = sex;
  s.bodies_ = n;
  s.topology_version_ = bodies[0]->model.topology_version;
  // Entry scales from the first body's layout (to_vector: per section centre,
  // normal, reference, radii, tension).
  {
    std::vector<double> scale;
    for (const auto& sec : bodies[0]->model.sections) {
      for (int k = 0; k < 3; ++k) scale.push_back(1);
      for (int k = 0; k < 6; ++k) scale.push_back(kDirectionScale);
      for (int k = 0; k < sec.radii.size(); ++k) scale.push_back(1);
      scale.push_back(kTensionScale);
    }
    s.scale_ = Eigen::Map<Eigen::VectorXd>(scale.data(), Eigen::Index(scale.size()));
  }
  const int p = int(s.scale_.size());
  Eigen::MatrixXd X(n, p);
  Eigen::MatrixXd Y(n, m);
  for (int i = 0; i < n; ++i) {
    const auto& b = *bodies[i];
    if (b.model.topology_version != s.topology_version_ || b.model.sections.size() != bodies[0]->model.sections.size())
      throw InvalidInputError(fmt::format("{}: a body of another topology than {}", b.id, bodies[0]->id));
    const Eigen::VectorXd x = b.model.to_vector();
    if (x.size() != p)
      throw InvalidInputError(fmt::format("{}: a body vector of {} entries, {} expected", b.id, x.size(), p));
    if (int(b.measurements.values.size()) != m)
      throw InvalidInputError(fmt::format("{}: {} measurements, the catalogue has {}", b.id,
                                          b.measurements.values.size(), m));
    X.row(i) = x.cwiseProduct(s.scale_).transpose();
    for (int j = 0; j < m; ++j) Y(i, j) = b.measurements.values[std::size_t(j)];
  }
  s.space_ = fit_shape_space(X, {.keep_variance = opts.keep_variance,
                                 .max_components = std::min(opts.max_components, n - 1)});
  const int c = s.space_.components();
  s.quad_components_ = std::min(opts.quadratic_components, c);
  const Eigen::MatrixXd U =
      ((X.rowwise() - s.space_.mean().transpose()) * s.space_.basis()).array().rowwise() /
      s.space_.variances().cwiseSqrt().transpose().array();
  const int f = feature_count(c, s.quad_components_);
  Eigen::MatrixXd Phi(n, f);
  for (int i = 0; i < n; ++i) Phi.row(i) = s.features(U.row(i).transpose()).transpose();

  // The forward model is fitted to what the generator will measure: the bodies as
  // the shape space reconstructs them (the dropped 0.5% of variance shrinks some
  // girths by centimetres, and their sensitivity with them). Its residual sd is
  // taken against the measurements of the bodies themselves, so prediction
  // intervals include what the truncation loses.
  Eigen::MatrixXd Yrec = Eigen::MatrixXd::Constant(n, m, kNaN);
  {
    std::atomic<int> next{0};
    std::vector<std::exception_ptr> errors(static_cast<std::size_t>(n));
    auto worker = [&] {
      for (;;) {
        const int i = next++;
        if (i >= n) return;
        try {
          const FeatureModel rec = s.model_of(U.row(i).transpose());
          validate_model(builtin_topology(), rec);
          const BodyMeasurement bm = measure_rings(evaluate_rings(rec));
          for (int j = 0; j < m; ++j) Yrec(i, j) = bm.values.values[std::size_t(j)];
        } catch (const InvalidInputError&) {
          // A reconstruction that fails validation leaves its row NaN (unused).
        } catch (...) {
          errors[std::size_t(i)] = std::current_exception();
        }
      }
    };
    const unsigned jobs = std::max(1u, std::min<unsigned>(opts.threads, unsigned(n)));
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < jobs; ++t) pool.emplace_back(worker);
    worker();
    for (auto& t : pool) t.join();
    for (auto& e : errors)
      if (e) std::rethrow_exception(e);
  }

  s.weights_ = Eigen::MatrixXd::Zero(m, f);
  s.quadratic_.assign(std::size_t(m), false);
  s.resid_sd_ = Eigen::VectorXd::Constant(m, kNaN);
  const int every = opts.holdout_share > 0 ? std::max(2, int(std::lround(1 / opts.holdout_share))) : 0;
  for (int j = 0; j < m; ++j) {
    std::vector<int> rows, fit_rows, hold_rows;
    for (int i = 0; i < n; ++i)
      if (std::isfinite(Y(i, j)) && std::isfinite(Yrec(i, j))) {
        rows.push_back(i);
        (every && int(rows.size()) % every == 0 ? hold_rows : fit_rows).push_back(i);
      }
    if (int(rows.size()) < 8) continue;  // never measurable on these bodies
    // y: the reconstructed bodies' values (fitted); t: the bodies' own (truth).
    auto take = [&](const std::vector<int>& r, int cols, Eigen::MatrixXd& A, Eigen::VectorXd& y,
                    Eigen::VectorXd& t) {
      A.resize(Eigen::Index(r.size()), cols);
      y.resize(Eigen::Index(r.size()));
      t.resize(Eigen::Index(r.size()));
      for (std::size_t k = 0; k < r.size(); ++k) {
        A.row(Eigen::Index(k)) = Phi.row(r[k]).head(cols);
        y[Eigen::Index(k)] = Yrec(r[k], j);
        t[Eigen::Index(k)] = Y(r[k], j);
      }
    };
    const int lin = 1 + c;
    bool quad = false;
    double hold_rmse = kNaN;
    if (hold_rows.size() >= 4) {
      Eigen::MatrixXd A, H;
      Eigen::VectorXd y, t, yh, th;
      take(fit_rows, f, A, y, t);
      take(hold_rows, f, H, yh, th);
      const Eigen::VectorXd wl = fit_ridge(A.leftCols(lin), y, opts.ridge);
      const double rl = rmse(H.leftCols(lin) * wl - yh);
      hold_rmse = rmse(H.leftCols(lin) * wl - th);
      if (f > lin) {
        const Eigen::VectorXd wq = fit_ridge(A, y, opts.ridge);
        const double rq = rmse(H * wq - yh);
        // Products only where they clearly help on bodies they were not fitted to.
        if (rq < 0.95 * rl) quad = true, hold_rmse = rmse(H * wq - th);
      }
    }
    Eigen::MatrixXd A;
    Eigen::VectorXd y, t;
    const int cols = quad ? f : lin;
    take(rows, cols, A, y, t);
    const Eigen::VectorXd w = fit_ridge(A.leftCols(cols), y, opts.ridge);
    s.weights_.row(j).head(cols) = w.transpose();
    s.quadratic_[std::size_t(j)] = quad;
    const double dof = std::max(1.0, double(rows.size()) - std::min(double(cols), 0.5 * double(rows.size())));
    const double in_sample = std::sqrt((A * w - t).squaredNorm() / dof);
    // Held-out error is the honest one for prediction intervals; the in-sample one
    // (corrected for fitted weights) stands in on sets too small for a hold-out.
    s.resid_sd_[j] = std::isfinite(hold_rmse) ? std::max(hold_rmse, in_sample) : in_sample;
    s.resid_sd_[j] = std::max(s.resid_sd_[j], 1e-3);
  }

  // Measurement statistics, pairwise over the bodies where both were measurable.
  s.m_mean_ = Eigen::VectorXd::Constant(m, kNaN);
  s.m_cov_ = Eigen::MatrixXd::Constant(m, m, kNaN);
  for (int j = 0; j < m; ++j) {
    double sum = 0;
    int cnt = 0;
    for (int i = 0; i < n; ++i)
      if (std::isfinite(Y(i, j))) sum += Y(i, j), ++cnt;
    if (cnt >= 2) s.m_mean_[j] = sum / cnt;
  }
  for (int a = 0; a < m; ++a)
    for (int b = a; b < m; ++b) {
      if (!std::isfinite(s.m_mean_[a]) || !std::isfinite(s.m_mean_[b])) continue;
      double sum = 0;
      int cnt = 0;
      for (int i = 0; i < n; ++i)
        if (std::isfinite(Y(i, a)) && std::isfinite(Y(i, b)))
          sum += (Y(i, a) - s.m_mean_[a]) * (Y(i, b) - s.m_mean_[b]), ++cnt;
      if (cnt >= 2) s.m_cov_(a, b) = s.m_cov_(b, a) = sum / (cnt - 1);
    }
  s.train_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

nlohmann::json cross_validate(const TrainingSet& all, Sex sex, const TrainOptions& opts) {
  if (opts.folds < 2) throw InvalidInputError("Violated constraint: TrainOptions::folds >= 2");
  const auto start = std::chrono::steady_clock::now();
  const Catalogue& cat = builtin_catalogue();
  const int m = int(cat.size());
  std::vector<int> ids;
  for (int i = 0; i < int(all.size()); ++i)
    if (all[std::size_t(i)].sex == sex) ids.push_back(i);
  const int n = int(ids.size());
  // Each fold trains on the others, which fit_surrogate needs 8 or more of.
  if (n < 2 * opts.folds || n - (n + opts.folds - 1) / opts.folds < 8)
    throw InvalidInputError(fmt::format(
        "{}-fold cross-validation of {} {} bodies leaves too few to train each fold (8); use "
        "fewer folds or more bodies",
        opts.folds, n, to_string(sex)));
  // Folds by subject: order by a hash of the id, deal round-robin.
  std::vector<int> order(ids);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const auto ha = hash_id(all[std::size_t(a)].id), hb = hash_id(all[std::size_t(b)].id);
    return ha != hb ? ha < hb : all[std::size_t(a)].id < all[std::size_t(b)].id;
  });
  std::vector<int> fold_of(all.size(), -1);
  for (int k = 0; k < n; ++k) fold_of[std::size_t(order[std::size_t(k)])] = k % opts.folds;
  std::vector<int> input_idx;
  for (const auto& name : opts.cv_inputs) input_idx.push_back(cat.index(name));

  // Per fold: errors and |z| per measurement, merged after.
  struct Acc {
    std::vector<std::vector<double>> err, z;
  };
  std::vector<Acc> acc(std::size_t(opts.folds));
  std::vector<std::exception_ptr> errors(std::size_t(opts.folds));
  std::atomic<int> next{0};
  auto worker = [&] {
    for (;;) {
      const int fold = next++;
      if (fold >= opts.folds) return;
      try {
        TrainingSet train_set, test_set;
        for (int i : ids)
          (fold_of[std::size_t(i)] == fold ? test_set : train_set).push_back(all[std::size_t(i)]);
        TrainOptions inner = opts;
        inner.threads = 1;  // the folds already run in parallel
        const Surrogate s = fit_surrogate(train_set, sex, inner);
        Acc& a = acc[std::size_t(fold)];
        a.err.assign(std::size_t(m), {});
        a.z.assign(std::size_t(m), {});
        for (const auto& b : test_set) {
          std::map<std::string, double> given;
          for (int j : input_idx) {
            const double v = b.measurements.values[std::size_t(j)];
            if (std::isfinite(v) && std::isfinite(s.residual_sd(j))) given[cat.measurements[std::size_t(j)].name] = v;
          }
          if (given.empty()) continue;
          const Prediction p = s.predict(given);
          for (int j = 0; j < m; ++j) {
            if (std::find(input_idx.begin(), input_idx.end(), j) != input_idx.end()) continue;
            const double truth = b.measurements.values[std::size_t(j)];
            if (!std::isfinite(truth) || !std::isfinite(p.values[j])) continue;
            a.err[std::size_t(j)].push_back(p.values[j] - truth);
            a.z[std::size_t(j)].push_back(std::abs(p.values[j] - truth) / p.sd[j]);
          }
        }
      } catch (...) {
        errors[std::size_t(fold)] = std::current_exception();
      }
    }
  };
  const unsigned jobs = std::max(1u, std::min<unsigned>(opts.threads, unsigned(opts.folds)));
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < jobs; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);

  nlohmann::json per = nlohmann::json::object();
  double cov_sum = 0;
  int cov_n = 0;
  for (int j = 0; j < m; ++j) {
    std::vector<double> err, z;
    for (const Acc& a : acc) {
      err.insert(err.end(), a.err[std::size_t(j)].begin(), a.err[std::size_t(j)].end());
      z.insert(z.end(), a.z[std::size_t(j)].begin(), a.z[std::size_t(j)].end());
    }
    if (err.empty()) continue;
    double mae = 0, sq = 0, bias = 0;
    for (double e : err) mae += std::abs(e), sq += e * e, bias += e;
    const double cnt = double(err.size());
    const double inside = double(std::count_if(z.begin(), z.end(), [](double v) { return v <= 1.959964; }));
    per[cat.measurements[std::size_t(j)].name] = {{"n", err.size()},
                                                 {"mae", mae / cnt},
                                                 {"rmse", std::sqrt(sq / cnt)},
                                                 {"bias", bias / cnt},
                                                 {"coverage95", inside / cnt}};
    cov_sum += inside / cnt;
    ++cov_n;
  }
  return {{"folds", opts.folds},
          {"subjects", n},
          {"sex", to_string(sex)},
          {"inputs", opts.cv_inputs},
          {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()},
          {"mean_coverage95", cov_n ? cov_sum / cov_n : kNaN},
          {"measurements", per}};
}

std::string TrainResult::brief_report() const {
  const Surrogate& s = surrogate;
  std::string out = fmt::format("{} surrogate: {} bodies, {} shape components ({:.2f}% of the variance), {:.1f} s",
                                to_string(s.sex()), s.training_bodies(), s.components(),
                                100 * s.shape_space().explained_variance(), seconds);
  const auto& cv = s.cv_report();
  if (cv.is_object() && cv.contains("measurements")) {
    double mae = 0;
    int k = 0;
    for (const auto& [name, v] : cv["measurements"].items()) mae += v["mae"].get<double>(), ++k;
    out += fmt::format("; {}-fold CV from {} inputs: mean MAE {:.1f} mm over {} measurements, 95% interval coverage {:.1f}%",
                       cv["folds"].get<int>(), cv["inputs"].size(), k ? mae / k : kNaN, k,
                       100 * num_or_nan(cv["mean_coverage95"]));
  }
  return out;
}

TrainResult train(const TrainingSet& set, Sex sex, const TrainOptions& opts) {
  const auto start = std::chrono::steady_clock::now();
  TrainResult r;
  r.surrogate = fit_surrogate(set, sex, opts);
  if (opts.folds >= 2) r.surrogate.set_cv_report(cross_validate(set, sex, opts));
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

std::vector<TrainResult> train_sexes(const TrainingSet& set, std::optional<Sex> sex,
                                     const TrainOptions& opts) {
  std::vector<TrainResult> out;
  for (Sex s : {Sex::female, Sex::male}) {
    if (sex && s != *sex) continue;
    const bool any = std::any_of(set.begin(), set.end(), [&](const TrainingBody& b) { return b.sex == s; });
    if (any) out.push_back(train(set, s, opts));
  }
  if (out.empty())
    throw InvalidInputError(sex ? fmt::format("no {} bodies to train on", to_string(*sex))
                                : std::string("no bodies to train on"));
  return out;
}

// ---- JSON -----------------------------------------------------------------------

namespace {

nlohmann::json vec_json(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(std::isfinite(v[i]) ? nlohmann::json(v[i]) : nlohmann::json());
  return a;
}

Eigen::VectorXd json_vec(const nlohmann::json& a, const std::string& what, const std::string& src,
                         Eigen::Index expect = -1) {
  if (!a.is_array()) throw InvalidInputError(fmt::format("{}: \"{}\" is not an array", src, what));
  if (expect >= 0 && Eigen::Index(a.size()) != expect)
    throw InvalidInputError(fmt::format("{}: \"{}\" has {} entries, {} expected", src, what, a.size(), expect));
  Eigen::VectorXd v(Eigen::Index(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i].is_number() && !a[i].is_null())
      throw InvalidInputError(fmt::format("{}: \"{}\" entry {} is not a number", src, what, i));
    v[Eigen::Index(i)] = num_or_nan(a[i]);
  }
  return v;
}

const nlohmann::json& member(const nlohmann::json& doc, const char* key, const std::string& src) {
  if (!doc.is_object() || !doc.contains(key))
    throw InvalidInputError(fmt::format("{}: no \"{}\" in the surrogate", src, key));
  return doc[key];
}

}  // namespace

nlohmann::json Surrogate::to_json() const {
  const Catalogue& cat = builtin_catalogue();
  nlohmann::json basis = nlohmann::json::array();
  for (int k = 0; k < space_.components(); ++k) basis.push_back(vec_json(space_.basis().col(k)));
  nlohmann::json meas = nlohmann::json::object();
  nlohmann::json cov = nlohmann::json::array();
  for (std::size_t j = 0; j < cat.size(); ++j) {
    const int jj = int(j);
    meas[cat.measurements[j].name] = {
        {"weights", vec_json(weights_.row(jj).transpose())},
        {"quadratic", bool(quadratic_[j])},
        {"residual_sd", std::isfinite(resid_sd_[jj]) ? nlohmann::json(resid_sd_[jj]) : nlohmann::json()},
        {"mean", std::isfinite(m_mean_[jj]) ? nlohmann::json(m_mean_[jj]) : nlohmann::json()}};
    cov.push_back(vec_json(m_cov_.row(jj).transpose()));
  }
  nlohmann::json names = nlohmann::json::array();
  for (const auto& spec : cat.measurements) names.push_back(spec.name);
  return {{"format", "sartor-surrogate-model"},
          {"version", 1},
          {"sex", to_string(sex_)},
          {"topology_version", topology_version_},
          {"catalogue_version", cat.version},
          {"training_bodies", bodies_},
          {"train_seconds", train_seconds_},
          {"scale", vec_json(scale_)},
          {"shape_space",
           {{"mean", vec_json(space_.mean())},
            {"basis_columns", basis},
            {"variances", vec_json(space_.variances())},
            {"explained_variance", space_.explained_variance()}}},
          {"quadratic_components", quad_components_},
          {"measurement_names", names},
          {"measurements", meas},
          {"measurement_covariance", cov},
          {"cv_report", cv_}};
}

Surrogate Surrogate::from_json(const nlohmann::json& doc, const std::string& src) {
  const Catalogue& cat = builtin_catalogue();
  if (!doc.is_object() || doc.value("format", "") != "sartor-surrogate-model")
    throw InvalidInputError(fmt::format("{}: not a sartor surrogate model", src));
  if (doc.value("version", 0) != 1)
    throw InvalidInputError(fmt::format("{}: surrogate format version {} (this sartor reads 1)", src,
                                        doc.value("version", 0)));
  Surrogate s;
  try {
    s.sex_ = parse_sex(member(doc, "sex", src).get<std::string>());
    s.topology_version_ = member(doc, "topology_version", src).get<int>();
    s.bodies_ = doc.value("training_bodies", 0);
    s.train_seconds_ = doc.value("train_seconds", 0.0);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInputError(fmt::format("{}: {}", src, e.what()));
  }
  if (s.topology_version_ != builtin_topology().version)
    throw InvalidInputError(fmt::format("{}: trained on topology version {}, this sartor has {}", src,
                                        s.topology_version_, builtin_topology().version));
  const auto& names = member(doc, "measurement_names", src);
  bool same = names.is_array() && names.size() == cat.size();
  for (std::size_t j = 0; same && j < cat.size(); ++j)
    same = names[j].is_string() && names[j].get<std::string>() == cat.measurements[j].name;
  if (!same)
    throw InvalidInputError(fmt::format("{}: trained with another measurement catalogue; retrain it", src));
  s.scale_ = json_vec(member(doc, "scale", src), "scale", src);
  const auto& sp = member(doc, "shape_space", src);
  const Eigen::VectorXd mean = json_vec(member(sp, "mean", src), "shape_space.mean", src, s.scale_.size());
  const Eigen::VectorXd var = json_vec(member(sp, "variances", src), "shape_space.variances", src);
  const auto& cols = member(sp, "basis_columns", src);
  if (!cols.is_array() || Eigen::Index(cols.size()) != var.size() || var.size() < 1)
    throw InvalidInputError(fmt::format("{}: shape_space.basis_columns does not match the variances", src));
  Eigen::MatrixXd basis(mean.size(), var.size());
  for (int k = 0; k < var.size(); ++k)
    basis.col(k) = json_vec(cols[std::size_t(k)], "shape_space.basis_columns", src, mean.size());
  if (!mean.allFinite() || !basis.allFinite() || !var.allFinite() || (var.array() <= 0).any() ||
      !s.scale_.allFinite() || (s.scale_.array() <= 0).any())
    throw InvalidInputError(fmt::format("{}: the shape space holds non-finite or non-positive values", src));
  const auto& ex = member(sp, "explained_variance", src);
  s.space_ = ShapeSpace(mean, basis, var, ex.is_number() ? ex.get<double>() : kNaN);
  const auto& q = member(doc, "quadratic_components", src);
  if (!q.is_number_integer() || q.get<int>() < 0 || q.get<int>() > var.size())
    throw InvalidInputError(fmt::format("{}: bad quadratic_components", src));
  s.quad_components_ = q.get<int>();
  const int m = int(cat.size()), f = feature_count(int(var.size()), s.quad_components_);
  s.weights_.resize(m, f);
  s.quadratic_.assign(std::size_t(m), false);
  s.resid_sd_.resize(m);
  s.m_mean_.resize(m);
  const auto& meas = member(doc, "measurements", src);
  const auto& cov = member(doc, "measurement_covariance", src);
  if (!cov.is_array() || int(cov.size()) != m)
    throw InvalidInputError(fmt::format("{}: measurement_covariance is not {} rows", src, m));
  s.m_cov_.resize(m, m);
  for (int j = 0; j < m; ++j) {
    const std::string& name = cat.measurements[std::size_t(j)].name;
    const auto& e = member(meas, name.c_str(), src);
    s.weights_.row(j) = json_vec(member(e, "weights", src), name + ".weights", src, f).transpose();
    s.quadratic_[std::size_t(j)] = e.value("quadratic", false);
    s.resid_sd_[j] = num_or_nan(member(e, "residual_sd", src));
    s.m_mean_[j] = num_or_nan(member(e, "mean", src));
    s.m_cov_.row(j) = json_vec(cov[std::size_t(j)], "measurement_covariance", src, m).transpose();
    if (std::isfinite(s.resid_sd_[j]) && (!s.weights_.row(j).allFinite() || s.resid_sd_[j] <= 0))
      throw InvalidInputError(fmt::format("{}: the forward model of {} is malformed", src, name));
  }
  s.cv_ = doc.contains("cv_report") ? doc["cv_report"] : nlohmann::json();
  return s;
}

nlohmann::json surrogates_to_json(const std::vector<Surrogate>& models) {
  nlohmann::json by_sex = nlohmann::json::object();
  for (const auto& s : models) by_sex[to_string(s.sex())] = s.to_json();
  return {{"format", "sartor-surrogate"}, {"version", 1}, {"models", by_sex}};
}

std::vector<Surrogate> surrogates_from_json(const nlohmann::json& doc, const std::string& src) {
  if (doc.is_object() && doc.value("format", "") == "sartor-surrogate-model")
    return {Surrogate::from_json(doc, src)};
  if (!doc.is_object() || doc.value("format", "") != "sartor-surrogate")
    throw InvalidInputError(fmt::format("{}: not a sartor surrogate file (no \"format\": \"sartor-surrogate\")", src));
  const auto& models = member(doc, "models", src);
  if (!models.is_object() || models.empty())
    throw InvalidInputError(fmt::format("{}: no surrogate models in the file", src));
  std::vector<Surrogate> out;
  for (const auto& [sex, m] : models.items()) {
    Surrogate s = Surrogate::from_json(m, src + " (" + sex + ")");
    if (to_string(s.sex()) != sex)
      throw InvalidInputError(fmt::format("{}: the model under \"{}\" is {}", src, sex, to_string(s.sex())));
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<Surrogate> read_surrogates(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fmt::format("{}: cannot read the file", path.string()));
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInputError(fmt::format("{}: not JSON: {}", path.string(), e.what()));
  }
  return surrogates_from_json(doc, path.string());
}

void write_surrogates(const fs::path& path, const std::vector<Surrogate>& models) {
  modeling::detail::write_file_atomically(path, surrogates_to_json(models).dump() + "\n");
}

}  // namespace sartor::surrogate
