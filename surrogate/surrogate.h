#pragma once
/// \file The trained measurement-to-body surrogate of one sex, and its training.
///
///     TrainingSet set = read_training_models("bodies", modeling::Sex::female);
///     TrainResult r = train(set, modeling::Sex::female);          // with 5-fold CV
///     Prediction p = r.surrogate.predict({{"stature", 1650}, {"hip_girth", 1000}});
///     modeling::FeatureModel body = r.surrogate.model_of(p.coefficients);
///     std::string text = r.surrogate.to_json().dump();            // to a file or the database
///
/// The method. Bodies are flat feature-model vectors (FeatureModel::to_vector, the
/// frame directions scaled to millimetres at a 300 mm lever so all entries are
/// comparable); a shape space keeps the principal components explaining 99.5% of
/// their variance. Coefficients are standardised (u = c / sd), so the population
/// prior is N(0, I) and |u| is the Mahalanobis distance of a body. A forward
/// regression maps u to every catalogue measurement: linear in u, plus the
/// products of the leading components where a held-out part of the training set
/// shows they help; it is fitted with Ceres as ridge-regularised least squares.
/// Any subset of measurements then conditions the body: the coefficients minimise
/// |u|^2 + sum over the given j of ((f_j(u) - t_j) / s_j)^2 (Ceres), s_j the
/// forward model's residual sd. With a linear f this is exactly the Gaussian
/// conditional of the joint model of shape and measurements, so one model serves
/// every subset; the nonlinear terms correct it where girths bend. Prediction
/// intervals of the measurements not given come from the posterior covariance
/// (I + J^T S^-2 J)^-1 pushed through the forward Jacobian, plus each
/// measurement's residual variance.

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "modeling/core/feature_model.h"
#include "modeling/synth/population.h"
#include "surrogate/shape_space.h"
#include "surrogate/training_set.h"

namespace sartor::surrogate {

/// The tape measurements a tailor gives and the surrogate is built for (catalogue
/// names; bust_girth is the chest girth for men). Any subset conditions a body.
const std::vector<std::string>& key_measurements();

/// A body predicted from some measurements.
struct Prediction {
  Eigen::VectorXd coefficients;   ///< #C standardised shape coefficients u
  Eigen::VectorXd values;         ///< #M forward-model value of every catalogue entry (NaN: none)
  Eigen::VectorXd sd;             ///< #M predictive sd (mm) of each; given ones too
  Eigen::MatrixXd covariance;     ///< #C by #C posterior covariance of u
  double mahalanobis = 0;         ///< |u|: the body's distance from the mean body, in sd
  int iterations = 0;             ///< Ceres iterations
};

/// Options of Surrogate::predict.
struct PredictOptions {
  /// Residual sd of a given measurement is max(the forward model's, this), mm.
  double min_sd_mm = 0.5;
  /// Offsets added to the forward model of given measurements (catalogue name ->
  /// mm), so the generator can correct it by what the mesh measures.
  std::map<std::string, double> bias{};
  /// Start from these coefficients (#C) instead of the mean body.
  std::optional<Eigen::VectorXd> start{};
  /// When > 0, the sd of every given measurement instead (mm): the generator's
  /// refinement pins the given values with a small one.
  double fixed_sd_mm = 0;
};

/// Options of train.
struct TrainOptions {
  double keep_variance = 0.995;   ///< share of body variance the shape space keeps
  int max_components = 120;       ///< never more shape components than this
  int quadratic_components = 4;   ///< leading components whose products may enter the
                                  ///< forward model (0: linear only)
  double ridge = 0.01;            ///< ridge weight on the forward weights (mm^2 per unit weight^2)
  double holdout_share = 0.2;     ///< part of the set that decides linear vs quadratic
  int folds = 5;                  ///< cross-validation folds by subject (0 or 1: none)
  /// Inputs the cross-validation conditions on.
  std::vector<std::string> cv_inputs{"stature", "bust_girth", "waist_girth", "hip_girth"};
  unsigned threads = 1;           ///< worker threads (reconstructed bodies, folds)
};

/// A trained surrogate for one sex.
class Surrogate {
 public:
  modeling::Sex sex() const { return sex_; }
  int components() const { return space_.components(); }   ///< C
  const ShapeSpace& shape_space() const { return space_; }
  int training_bodies() const { return bodies_; }
  /// Whether the forward model of catalogue entry j is quadratic in the leading components.
  bool is_quadratic(int j) const { return quadratic_[j]; }
  /// Forward-model residual sd of catalogue entry j (mm; NaN when the entry was
  /// never measurable).
  double residual_sd(int j) const { return resid_sd_[j]; }
  /// Training-set mean and covariance of the catalogue measurements (#M, #M by #M).
  const Eigen::VectorXd& measurement_mean() const { return m_mean_; }
  const Eigen::MatrixXd& measurement_covariance() const { return m_cov_; }

  /// Standardised coefficients (#C) of a body.
  Eigen::VectorXd coefficients_of(const modeling::FeatureModel& model) const;
  /// The body of standardised coefficients (#C); landmarks are left empty (measure fills them).
  modeling::FeatureModel model_of(const Eigen::VectorXd& u) const;
  /// Forward-model value of every catalogue entry (#M; NaN where there is none).
  Eigen::VectorXd forward(const Eigen::VectorXd& u) const;
  /// Jacobian of forward (#M by #C; rows of zeros where there is none).
  Eigen::MatrixXd forward_jacobian(const Eigen::VectorXd& u) const;

  /// \brief Condition a body on measurements (catalogue name -> mm).
  /// \throw InvalidInputError for an unknown name, a measurement the surrogate has no
  /// model of, a non-finite value, or no measurement at all.
  Prediction predict(const std::map<std::string, double>& given,
                     const PredictOptions& opts = {}) const;

  /// \brief Mahalanobis distance of the given measurements from the training
  /// population (their joint mean and covariance), in sd.
  double input_mahalanobis(const std::map<std::string, double>& given) const;

  /// The document: format, sex, shape space, forward model, measurement statistics
  /// and (when set) the cross-validation report.
  nlohmann::json to_json() const;
  /// \brief Parse a document written by to_json.
  /// \param source_name names the document in error messages
  /// \throw InvalidInputError naming `source_name` for a malformed document.
  static Surrogate from_json(const nlohmann::json& doc, const std::string& source_name);

  /// Cross-validation report (null when trained without).
  const nlohmann::json& cv_report() const { return cv_; }
  void set_cv_report(nlohmann::json report) { cv_ = std::move(report); }

 private:
  friend Surrogate fit_surrogate(const TrainingSet&, modeling::Sex, const TrainOptions&);
  Eigen::VectorXd features(const Eigen::VectorXd& u) const;

  modeling::Sex sex_ = modeling::Sex::female;
  int topology_version_ = 0;
  ShapeSpace space_;
  Eigen::VectorXd scale_;        ///< #P: body vector entry -> shape-space entry
  int quad_components_ = 0;      ///< Q: leading components whose products are features
  Eigen::MatrixXd weights_;      ///< #M by #F forward weights (1, u, u_a u_b for a <= b < Q)
  std::vector<bool> quadratic_;  ///< #M: uses the product terms
  Eigen::VectorXd resid_sd_;     ///< #M
  Eigen::VectorXd m_mean_;       ///< #M
  Eigen::MatrixXd m_cov_;        ///< #M by #M
  int bodies_ = 0;
  double train_seconds_ = 0;
  nlohmann::json cv_;
};

/// \brief Fit a surrogate to the bodies of one sex in `set`, without cross-validation.
/// \throw InvalidInputError for fewer than 8 bodies of that sex, bodies of other
/// topologies, or invalid options.
Surrogate fit_surrogate(const TrainingSet& set, modeling::Sex sex, const TrainOptions& opts = {});

/// \brief k-fold cross-validation by subject: each fold's bodies are predicted from
/// opts.cv_inputs by a surrogate trained on the others. The report:
///
///     {"folds": 5, "subjects": 300, "inputs": [...], "seconds": 1.2,
///      "mean_coverage95": 0.95,
///      "measurements": {"thigh_girth": {"n": 300, "mae": 14.1, "rmse": 18.0,
///                       "bias": 0.3, "coverage95": 0.95}, ...}}
///
/// (mae, rmse and bias in mm; coverage95 is the share of true values inside the
/// 95% prediction interval). Predictions use the forward model, not a built mesh.
nlohmann::json cross_validate(const TrainingSet& set, modeling::Sex sex,
                              const TrainOptions& opts = {});

/// A trained surrogate with its cross-validation report.
struct TrainResult {
  Surrogate surrogate;            ///< fitted to every body; cv_report() set
  double seconds = 0;             ///< wall time of fit and cross-validation
  std::string brief_report() const;
};

/// \brief fit_surrogate on every body of `sex` plus cross_validate (when
/// opts.folds >= 2): the one call the CLI and a database use.
TrainResult train(const TrainingSet& set, modeling::Sex sex, const TrainOptions& opts = {});

/// \brief train() for each sex present in `set` (or only `sex`): what `sartor train`
/// does after loading its bodies, and what a database-backed trainer calls.
/// \throw InvalidInputError when `set` has no bodies (of `sex`), and as train.
std::vector<TrainResult> train_sexes(const TrainingSet& set,
                                     std::optional<modeling::Sex> sex = std::nullopt,
                                     const TrainOptions& opts = {});

/// \brief Surrogates of both sexes (either may be absent) as one document,
/// {"format": "sartor-surrogate", "version": 1, "models": {"female": {...}, ...}}.
nlohmann::json surrogates_to_json(const std::vector<Surrogate>& models);
/// \brief Parse such a document (or a single surrogate's).
/// \throw InvalidInputError naming `source_name` when malformed.
std::vector<Surrogate> surrogates_from_json(const nlohmann::json& doc,
                                            const std::string& source_name);
/// \brief Read a surrogate file. \throw IoError when unreadable; InvalidInputError as above.
std::vector<Surrogate> read_surrogates(const std::filesystem::path& path);
/// \brief Write one (through `path`.tmp and a rename). \throw IoError.
void write_surrogates(const std::filesystem::path& path, const std::vector<Surrogate>& models);

/// \brief The squared radius of a k-variable standard Gaussian that is as rare as a
/// one-variable value beyond `sigma` sd (the chi-square quantile of the same tail).
double equivalent_radius2(int k, double sigma);

}  // namespace sartor::surrogate
