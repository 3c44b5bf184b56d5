#include "db/store.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#include "db/sha256.h"
#include "modeling/body/template_mesh.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"

namespace sartor::db {

using namespace sartor::modeling;

static_assert(std::endian::native == std::endian::little,
              "blobs are stored little-endian as the machine's own bytes");

namespace {

template <typename T>
std::vector<std::uint8_t> to_bytes(const T* data, std::size_t n) {
  std::vector<std::uint8_t> out(n * sizeof(T));
  if (n) std::memcpy(out.data(), data, out.size());
  return out;
}

bool valid_sex(const std::string& s) { return s == "female" || s == "male" || s == "unknown"; }

std::vector<std::uint8_t> faces_blob(const Faces& faces) {
  std::vector<std::int32_t> f(static_cast<std::size_t>(faces.size()));
  for (Eigen::Index i = 0; i < faces.rows(); ++i)
    for (int k = 0; k < 3; ++k) f[std::size_t(3 * i + k)] = faces(i, k);
  return to_bytes(f.data(), f.size());
}

std::string blob_hash(const std::vector<std::uint8_t>& b) {
  Sha256 h;
  h.update(std::span<const std::uint8_t>(b));
  return h.hex();
}

ScanRecord read_scan_row(Statement& q) {
  // Columns: id, subject_id, content_hash, file_name, point_count, units,
  // pipeline_version, status, error, created
  ScanRecord r;
  r.id = q.column_int64(0);
  if (!q.column_is_null(1)) r.subject_id = q.column_int64(1);
  r.info.content_hash = q.column_text(2);
  r.info.file_name = q.column_text(3);
  r.info.point_count = q.column_int64(4);
  r.info.units = q.column_text(5);
  r.info.pipeline_version = q.column_text(6);
  r.status = q.column_text(7);
  r.error = q.column_text(8);
  r.created = q.column_text(9);
  return r;
}

constexpr const char* kScanColumns =
    "id, subject_id, content_hash, file_name, point_count, units, pipeline_version, status, "
    "error, created";

void insert_scan(Database& db, const ScanInfo& s, std::optional<std::int64_t> subject,
                 const std::string* error) {
  Statement q = db.prepare(
      "INSERT INTO scans(subject_id, content_hash, file_name, point_count, units, "
      "pipeline_version, status, error) VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  if (subject) q.bind(1, *subject);
  else q.bind_null(1);
  q.bind(2, s.content_hash).bind(3, s.file_name).bind(4, s.point_count).bind(5, s.units);
  q.bind(6, s.pipeline_version).bind(7, subject ? "ok" : "failed");
  if (error) q.bind(8, *error);
  else q.bind_null(8);
  q.step();
}

}  // namespace

void store_template(Database& db) {
  const BodyTemplate& tmpl = BodyTemplate::builtin();
  const auto blob = faces_blob(tmpl.faces());
  const std::string hash = blob_hash(blob);
  Statement q = db.prepare("SELECT faces_hash, vertex_count FROM topologies WHERE version = ?");
  q.bind(1, tmpl.topology().version);
  if (q.step()) {
    if (q.column_text(0) != hash || q.column_int64(1) != tmpl.vertex_count())
      throw IoError(fmt::format(
          "{}: topology version {} is stored with another mesh connectivity than this sartor's; "
          "the topology changed without a version bump",
          db.name(), tmpl.topology().version));
    return;
  }
  Statement ins = db.prepare(
      "INSERT INTO topologies(version, name, vertex_count, face_count, faces, faces_hash) "
      "VALUES (?, ?, ?, ?, ?, ?)");
  ins.bind(1, tmpl.topology().version).bind(2, tmpl.topology().name);
  ins.bind(3, tmpl.vertex_count()).bind(4, tmpl.faces().rows()).bind(5, blob).bind(6, hash);
  ins.step();
}

PreparedBody prepare_body(const NewBody& body, const PositionCodecOptions& mesh) {
  const BodyTemplate& tmpl = BodyTemplate::builtin();
  const Catalogue& cat = builtin_catalogue();
  const std::string& who = body.subject.external_id;
  if (who.empty()) throw InvalidInputError("a body needs a subject external id");
  if (!valid_sex(body.subject.sex))
    throw InvalidInputError(fmt::format("{}: sex '{}' is not female, male or unknown", who, body.subject.sex));
  if (body.subject.age && !(std::isfinite(*body.subject.age) && *body.subject.age >= 0))
    throw InvalidInputError(fmt::format("{}: age {} is not a non-negative number of years", who, *body.subject.age));
  if (body.scan.content_hash.empty()) throw InvalidInputError(who + ": the scan has no content hash");
  if (body.model.topology_version != tmpl.topology().version)
    throw InvalidInputError(fmt::format("{}: model of topology version {}, this sartor has {}", who,
                                        body.model.topology_version, tmpl.topology().version));
  try {
    validate_model(tmpl.topology(), body.model);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(who + ": " + e.what());
  }
  if (body.measurements.values.size() != cat.size())
    throw InvalidInputError(fmt::format("{}: {} measurements, the catalogue has {}", who,
                                        body.measurements.values.size(), cat.size()));
  if (body.vertices.rows() != tmpl.vertex_count())
    throw InvalidInputError(fmt::format("{}: mesh of {} vertices, the template has {}", who,
                                        body.vertices.rows(), tmpl.vertex_count()));
  PreparedBody p;
  p.subject = body.subject;
  p.scan = body.scan;
  p.topology_version = body.model.topology_version;
  const Eigen::VectorXd v = body.model.to_vector();
  p.parameters = to_bytes(v.data(), std::size_t(v.size()));
  for (std::size_t i = 0; i < cat.size(); ++i)
    if (std::isfinite(body.measurements.values[i]))
      p.measurements.emplace_back(cat.measurements[i].name, body.measurements.values[i]);
  try {
    p.mesh = encode_positions(body.vertices, mesh);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(who + ": " + e.what());
  }
  return p;
}

std::int64_t insert_body(Database& db, const PreparedBody& body) {
  Transaction tx(db);
  {
    Statement q = db.prepare("SELECT id FROM subjects WHERE external_id = ?");
    q.bind(1, body.subject.external_id);
    if (q.step())
      throw InvalidInputError(fmt::format("{}: subject '{}' is already stored (id {})", db.name(),
                                          body.subject.external_id, q.column_int64(0)));
  }
  if (auto old = find_scan(db, body.scan.content_hash)) {
    if (old->status == "ok")
      throw InvalidInputError(fmt::format("{}: scan {} ({}) is already stored as subject {}",
                                          db.name(), body.scan.file_name,
                                          body.scan.content_hash.substr(0, 12), *old->subject_id));
    Statement del = db.prepare("DELETE FROM scans WHERE id = ?");
    del.bind(1, old->id);
    del.step();
  }
  Statement s = db.prepare("INSERT INTO subjects(external_id, sex, age, source) VALUES (?, ?, ?, ?)");
  s.bind(1, body.subject.external_id).bind(2, body.subject.sex);
  if (body.subject.age) s.bind(3, *body.subject.age);
  else s.bind_null(3);
  s.bind(4, body.subject.source);
  s.step();
  const std::int64_t id = db.last_insert_rowid();
  insert_scan(db, body.scan, id, nullptr);
  Statement fm = db.prepare(
      "INSERT INTO feature_models(subject_id, topology_version, parameters) VALUES (?, ?, ?)");
  fm.bind(1, id).bind(2, body.topology_version).bind(3, body.parameters);
  fm.step();
  Statement m = db.prepare("INSERT INTO measurements(subject_id, name, value) VALUES (?, ?, ?)");
  for (const auto& [name, value] : body.measurements) {
    m.reset();
    m.bind(1, id).bind(2, name).bind(3, value);
    m.step();
  }
  {
    // The matrix row: every catalogue column, NULL where no value is stored.
    const auto& cat = builtin_catalogue();
    std::string cols = "subject_id, sex, age", marks = "?, ?, ?";
    for (const auto& spec : cat.measurements) {
      cols += ", " + spec.name;
      marks += ", ?";
    }
    Statement x = db.prepare(fmt::format("INSERT INTO measurement_matrix({}) VALUES ({})", cols, marks));
    x.bind(1, id).bind(2, body.subject.sex);
    if (body.subject.age) x.bind(3, *body.subject.age);
    for (const auto& [name, value] : body.measurements) x.bind(4 + cat.index(name), value);
    x.step();
  }
  Statement mesh = db.prepare(
      "INSERT INTO meshes(subject_id, topology_version, positions, quantization_bits, "
      "max_error_mm, positions_hash) VALUES (?, ?, ?, ?, ?, ?)");
  mesh.bind(1, id).bind(2, body.topology_version).bind(3, body.mesh.blob);
  mesh.bind(4, body.mesh.quantization_bits).bind(5, body.mesh.max_error_mm).bind(6, body.mesh.hash);
  mesh.step();
  tx.commit();
  return id;
}

std::int64_t add_body(Database& db, const NewBody& body, const PositionCodecOptions& mesh) {
  return insert_body(db, prepare_body(body, mesh));
}

bool record_failed_scan(Database& db, const ScanInfo& scan, const std::string& error) {
  if (scan.content_hash.empty()) throw InvalidInputError(scan.file_name + ": a failed scan needs its content hash");
  Transaction tx(db);
  if (auto old = find_scan(db, scan.content_hash)) {
    if (old->status == "ok") return false;
    Statement del = db.prepare("DELETE FROM scans WHERE id = ?");
    del.bind(1, old->id);
    del.step();
  }
  insert_scan(db, scan, std::nullopt, &error);
  tx.commit();
  return true;
}

std::optional<ScanRecord> find_scan(Database& db, const std::string& content_hash) {
  Statement q = db.prepare(fmt::format("SELECT {} FROM scans WHERE content_hash = ?", kScanColumns));
  q.bind(1, content_hash);
  if (!q.step()) return std::nullopt;
  return read_scan_row(q);
}

std::vector<ScanRecord> list_scans(Database& db, const std::string& status) {
  Statement q = db.prepare(fmt::format("SELECT {} FROM scans WHERE ?1 = '' OR status = ?1 ORDER BY id",
                                       kScanColumns));
  q.bind(1, status);
  std::vector<ScanRecord> out;
  while (q.step()) out.push_back(read_scan_row(q));
  return out;
}

std::int64_t resolve_subject(Database& db, const std::string& ref) {
  const bool numeric = !ref.empty() && ref.find_first_not_of("0123456789") == std::string::npos;
  Statement q = db.prepare(numeric ? "SELECT id FROM subjects WHERE id = ? OR external_id = ?2"
                                   : "SELECT id FROM subjects WHERE external_id = ?2");
  if (numeric) q.bind(1, std::stoll(ref));
  q.bind(2, ref);
  if (!q.step()) throw InvalidInputError(fmt::format("{}: no body '{}' (neither an id nor an external id)", db.name(), ref));
  return q.column_int64(0);
}

StoredBody load_body(Database& db, std::int64_t id) {
  const BodyTemplate& tmpl = BodyTemplate::builtin();
  const Catalogue& cat = builtin_catalogue();
  StoredBody b;
  b.id = id;
  {
    Statement q = db.prepare("SELECT external_id, sex, age, source FROM subjects WHERE id = ?");
    q.bind(1, id);
    if (!q.step()) throw InvalidInputError(fmt::format("{}: no body with id {}", db.name(), id));
    b.subject.external_id = q.column_text(0);
    b.subject.sex = q.column_text(1);
    if (!q.column_is_null(2)) b.subject.age = q.column_double(2);
    b.subject.source = q.column_text(3);
  }
  const std::string where = fmt::format("{}: body {} ({})", db.name(), id, b.subject.external_id);
  {
    Statement q = db.prepare(fmt::format("SELECT {} FROM scans WHERE subject_id = ?", kScanColumns));
    q.bind(1, id);
    if (q.step()) b.scan = read_scan_row(q);
  }
  {
    Statement q = db.prepare("SELECT topology_version, parameters FROM feature_models WHERE subject_id = ?");
    q.bind(1, id);
    if (!q.step()) throw IoError(where + ": no feature model stored");
    if (q.column_int(0) != tmpl.topology().version)
      throw IoError(fmt::format("{}: feature model of topology version {}, this sartor has {}", where,
                                q.column_int(0), tmpl.topology().version));
    const auto blob = q.column_blob(1);
    const std::size_t n = std::size_t(tmpl.topology().parameter_count());
    if (blob.size() != n * sizeof(double))
      throw IoError(fmt::format("{}: feature model blob of {} bytes, expected {}", where, blob.size(),
                                n * sizeof(double)));
    Eigen::VectorXd v(static_cast<Eigen::Index>(n));
    std::memcpy(v.data(), blob.data(), blob.size());
    try {
      b.model = FeatureModel::from_vector(tmpl.topology(), v);
    } catch (const InvalidInputError& e) {
      throw IoError(where + ": damaged feature model: " + e.what());
    }
  }
  b.measurements.values.assign(cat.size(), std::nan(""));
  {
    Statement q = db.prepare("SELECT name, value FROM measurements WHERE subject_id = ?");
    q.bind(1, id);
    while (q.step()) {
      const int i = cat.find(q.column_text(0));
      if (i >= 0) b.measurements.values[std::size_t(i)] = q.column_double(1);
    }
  }
  {
    Statement q = db.prepare(
        "SELECT m.topology_version, m.positions, m.positions_hash, m.max_error_mm, t.faces, "
        "t.face_count, t.vertex_count FROM meshes m JOIN topologies t ON t.version = m.topology_version "
        "WHERE m.subject_id = ?");
    q.bind(1, id);
    if (!q.step()) throw IoError(where + ": no mesh stored");
    const auto blob = q.column_blob(1);
    b.mesh_bytes = blob.size();
    b.mesh_max_error_mm = q.column_double(3);
    b.mesh.vertices = decode_positions(blob, q.column_text(2), q.column_int64(6), where);
    const auto faces = q.column_blob(4);
    const Eigen::Index nf = q.column_int64(5);
    if (faces.size() != std::size_t(nf) * 3 * sizeof(std::int32_t))
      throw IoError(where + ": damaged template connectivity");
    b.mesh.faces.resize(nf, 3);
    std::memcpy(b.mesh.faces.data(), faces.data(), faces.size());
    if (b.mesh.faces.size() > 0 &&
        (b.mesh.faces.minCoeff() < 0 || b.mesh.faces.maxCoeff() >= b.mesh.vertices.rows()))
      throw IoError(where + ": template connectivity refers to a missing vertex");
  }
  return b;
}

std::vector<BodySummary> list_bodies(Database& db, const BodyFilter& filter) {
  const WhereClause w = parse_where(filter.where);
  std::vector<double> numbers;
  // Names are catalogue identifiers (checked by the parser): safe as columns.
  const std::string cond = w.to_sql([](const std::string& n) { return "x." + n; }, numbers);
  Statement q = db.prepare(
      "SELECT s.id, s.external_id, s.sex, s.age, s.source FROM subjects s JOIN measurement_matrix x ON "
      "x.subject_id = s.id WHERE (?1 IS NULL OR s.sex = ?1) AND (?2 IS NULL OR s.age >= ?2) AND "
      "(?3 IS NULL OR s.age <= ?3) AND " + cond + " ORDER BY s.id");
  if (filter.sex) q.bind(1, *filter.sex);
  if (filter.age_min) q.bind(2, *filter.age_min);
  if (filter.age_max) q.bind(3, *filter.age_max);
  for (std::size_t k = 0; k < numbers.size(); ++k) q.bind(4 + int(k), numbers[k]);
  std::vector<BodySummary> out;
  while (q.step()) {
    BodySummary s;
    s.id = q.column_int64(0);
    s.subject.external_id = q.column_text(1);
    s.subject.sex = q.column_text(2);
    if (!q.column_is_null(3)) s.subject.age = q.column_double(3);
    s.subject.source = q.column_text(4);
    out.push_back(std::move(s));
  }
  return out;
}

Eigen::MatrixXd load_model_vectors(Database& db, const std::vector<std::int64_t>& ids) {
  const Eigen::Index n = builtin_topology().parameter_count();
  Eigen::MatrixXd out(Eigen::Index(ids.size()), n);
  Statement q = db.prepare("SELECT parameters FROM feature_models WHERE subject_id = ?");
  for (std::size_t r = 0; r < ids.size(); ++r) {
    q.reset();
    q.bind(1, ids[r]);
    if (!q.step()) throw IoError(fmt::format("{}: body {} has no feature model", db.name(), ids[r]));
    const auto blob = q.column_blob(0);
    if (blob.size() != std::size_t(n) * sizeof(double))
      throw IoError(fmt::format("{}: body {}: feature model blob of {} bytes, expected {}", db.name(),
                                ids[r], blob.size(), std::size_t(n) * sizeof(double)));
    Eigen::VectorXd v(n);
    std::memcpy(v.data(), blob.data(), blob.size());
    out.row(Eigen::Index(r)) = v.transpose();
  }
  return out;
}

std::int64_t put_surrogate(Database& db, const std::string& sex, const std::string& model_json,
                           const std::string& cv_report_json) {
  if (sex != "female" && sex != "male" && sex != "both")
    throw InvalidInputError(fmt::format("surrogate sex '{}' is not female, male or both", sex));
  if (!nlohmann::json::accept(model_json)) throw InvalidInputError("surrogate model text is not JSON");
  if (!cv_report_json.empty() && !nlohmann::json::accept(cv_report_json))
    throw InvalidInputError("surrogate cross-validation report is not JSON");
  Statement q = db.prepare("INSERT INTO surrogates(sex, model_json, cv_report_json) VALUES (?, ?, ?)");
  q.bind(1, sex).bind(2, model_json);
  if (cv_report_json.empty()) q.bind_null(3);
  else q.bind(3, cv_report_json);
  q.step();
  return db.last_insert_rowid();
}

namespace {
std::optional<SurrogateRecord> read_surrogate(Statement& q) {
  if (!q.step()) return std::nullopt;
  SurrogateRecord r;
  r.id = q.column_int64(0);
  r.sex = q.column_text(1);
  r.created = q.column_text(2);
  r.model_json = q.column_text(3);
  r.cv_report_json = q.column_text(4);
  return r;
}
}  // namespace

std::optional<SurrogateRecord> get_surrogate(Database& db, const std::string& sex) {
  Statement q = db.prepare(
      "SELECT id, sex, created, model_json, cv_report_json FROM surrogates WHERE sex = ? "
      "ORDER BY created DESC, id DESC LIMIT 1");
  q.bind(1, sex);
  return read_surrogate(q);
}

std::optional<SurrogateRecord> get_surrogate_by_id(Database& db, std::int64_t id) {
  Statement q = db.prepare("SELECT id, sex, created, model_json, cv_report_json FROM surrogates WHERE id = ?");
  q.bind(1, id);
  return read_surrogate(q);
}

StoreSize store_size(Database& db) {
  StoreSize s;
  Statement q = db.prepare(
      "SELECT (SELECT count(*) FROM subjects), (SELECT coalesce(sum(length(positions)), 0) FROM meshes), "
      "(SELECT coalesce(sum(length(faces)), 0) FROM topologies), (SELECT count(*) FROM meshes)");
  q.step();
  s.bodies = q.column_int64(0);
  s.mesh_bytes = q.column_int64(1);
  s.template_bytes = q.column_int64(2);
  s.meshes = q.column_int64(3);
  Statement pc = db.prepare("PRAGMA page_count");
  pc.step();
  Statement ps = db.prepare("PRAGMA page_size");
  ps.step();
  s.file_bytes = pc.column_int64(0) * ps.column_int64(0);
  return s;
}

}  // namespace sartor::db
