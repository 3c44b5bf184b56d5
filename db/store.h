#pragma once
/// \file The body store: one body (subject, scan, feature model, measurements,
/// compressed mesh) written in one transaction, failed scans recorded with their
/// reason, look-ups by content hash, bodies loaded back (the mesh checked against
/// its hash), listed with filters; and the surrogate models.
///
///     Database db = open_store("survey.sartor", {.create = true});
///     std::int64_t id = add_body(db, {.subject = {.external_id = "p-0001", .sex = "female"},
///                                     .scan = scan_info, .model = r.model,
///                                     .measurements = r.measured.values,
///                                     .vertices = r.mesh.vertices});
///     StoredBody b = load_body(db, id);  // b.mesh: template faces + decoded positions

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "db/database.h"
#include "db/filter.h"
#include "db/mesh_codec.h"
#include "modeling/body/measure.h"
#include "modeling/core/feature_model.h"

namespace sartor::db {

/// Who a body is.
struct SubjectInfo {
  std::string external_id{};     ///< unique: the survey's id, a file stem, "synth-female-1-000003"
  std::string sex = "unknown"; ///< "female", "male" or "unknown"
  std::optional<double> age{};   ///< years
  std::string source{};          ///< where it came from ("scan", "populate --direct", ...)
};

/// Where a body came from.
struct ScanInfo {
  std::string content_hash{};      ///< SHA-256 (hex) of the scan file's bytes: unique
  std::string file_name{};         ///< file name (no folder) or a description
  std::int64_t point_count = 0;  ///< points in the scan
  std::string units = "mm";      ///< the scan file's units as detected
  std::string pipeline_version{};  ///< "sartor 0.1.0 process_scan", ...
};

/// One body to store.
struct NewBody {
  SubjectInfo subject{};
  ScanInfo scan{};
  modeling::FeatureModel model{};         ///< of the builtin topology
  modeling::Measurements measurements{};  ///< catalogue order; NaN values are not stored
  modeling::Points vertices{};            ///< #V by 3 mesh positions (mm) on the builtin template
};

/// A body with its blobs made, ready to insert (making them is the costly part, so
/// workers do it off the writer thread).
struct PreparedBody {
  SubjectInfo subject{};
  ScanInfo scan{};
  int topology_version = 0;
  std::vector<std::uint8_t> parameters{};  ///< the model's vector, float64 little-endian
  std::vector<std::pair<std::string, double>> measurements{};  ///< finite values only
  EncodedPositions mesh{};
};

/// \brief Check a body and make its blobs. Thread-safe; touches no database.
/// \throw InvalidInputError for an empty external id, an unknown sex, a negative
/// age, an empty content hash, a model that fails validate_model, measurements not
/// of the catalogue's length, or vertices not of the template's count.
PreparedBody prepare_body(const NewBody& body, const PositionCodecOptions& mesh = {});

/// \brief Insert a prepared body in one transaction (all of its rows or none). A
/// failed-scan record with the same content hash is replaced.
/// \return the subject id
/// \throw InvalidInputError when the external id or an ok scan with the content hash
/// is already stored; IoError for database failures. Either way nothing is written.
std::int64_t insert_body(Database& db, const PreparedBody& body);

/// prepare_body then insert_body.
std::int64_t add_body(Database& db, const NewBody& body, const PositionCodecOptions& mesh = {});

/// \brief Record a scan that could not be processed, with the reason. A second
/// failure of the same content replaces the record; a stored (ok) scan is left alone.
/// \return false when an ok scan with this hash is already stored (nothing written)
bool record_failed_scan(Database& db, const ScanInfo& scan, const std::string& error);

/// A row of the scans table.
struct ScanRecord {
  std::int64_t id = 0;
  std::optional<std::int64_t> subject_id{};  ///< the body it gave (ok scans)
  ScanInfo info{};
  std::string status{};  ///< "ok" or "failed"
  std::string error{};   ///< why it failed ("" when ok)
  std::string created{}; ///< ISO 8601 UTC
};

/// The scan stored under a content hash, if any.
std::optional<ScanRecord> find_scan(Database& db, const std::string& content_hash);

/// \brief Scan records, newest last; `status` "ok", "failed" or "" for all.
std::vector<ScanRecord> list_scans(Database& db, const std::string& status = "");

/// A body read back.
struct StoredBody {
  std::int64_t id = 0;
  SubjectInfo subject{};
  std::optional<ScanRecord> scan{};
  modeling::FeatureModel model{};
  modeling::Measurements measurements{};  ///< catalogue order; NaN where none is stored
  modeling::TriMesh mesh{};               ///< template faces, decoded positions (hash checked)
  double mesh_max_error_mm = 0;         ///< quantisation error bound recorded at encoding
  std::size_t mesh_bytes = 0;           ///< size of the stored blob
};

/// \brief Load a body. \throw InvalidInputError naming the database when there is
/// no subject `id`; IoError when its model or mesh is damaged (hash mismatch) or
/// of a topology this sartor does not have.
StoredBody load_body(Database& db, std::int64_t id);

/// \brief The subject id for `ref`: a number is an id, anything else an external id.
/// \throw InvalidInputError naming the database and `ref` when there is none.
std::int64_t resolve_subject(Database& db, const std::string& ref);

/// One row of list_bodies.
struct BodySummary {
  std::int64_t id = 0;
  SubjectInfo subject{};
};

/// \brief The bodies matching a filter, by id.
/// \throw InvalidInputError for a bad `where` expression.
std::vector<BodySummary> list_bodies(Database& db, const BodyFilter& filter = {});

/// \brief The feature-model vectors of some subjects (for means of groups).
/// \return one row per id in `ids` order, FeatureModel::to_vector layout
Eigen::MatrixXd load_model_vectors(Database& db, const std::vector<std::int64_t>& ids);

/// \brief Store the builtin template connectivity once for its topology version.
/// \throw IoError when the database holds another connectivity under that version.
void store_template(Database& db);

/// A stored surrogate model.
struct SurrogateRecord {
  std::int64_t id = 0;
  std::string sex{};             ///< "female", "male" or "both"
  std::string created{};         ///< ISO 8601 UTC
  std::string model_json{};      ///< the surrogate, as its own JSON text
  std::string cv_report_json{};  ///< its cross-validation report ("" when none)
};

/// \brief Store a surrogate (JSON texts kept verbatim). \return its id
/// \throw InvalidInputError for another sex or text that is not JSON.
std::int64_t put_surrogate(Database& db, const std::string& sex, const std::string& model_json,
                           const std::string& cv_report_json = "");

/// The newest surrogate for `sex`, if any.
std::optional<SurrogateRecord> get_surrogate(Database& db, const std::string& sex);
/// The surrogate with id `id`, if any.
std::optional<SurrogateRecord> get_surrogate_by_id(Database& db, std::int64_t id);

/// \brief Sizes and counts of a database: for the size goals.
struct StoreSize {
  std::int64_t bodies = 0;
  std::int64_t meshes = 0;          ///< bodies with a stored mesh
  std::int64_t mesh_bytes = 0;      ///< sum of the position blobs
  std::int64_t template_bytes = 0;  ///< connectivity blobs
  std::int64_t file_bytes = 0;      ///< page_count * page_size
};
StoreSize store_size(Database& db);

}  // namespace sartor::db
