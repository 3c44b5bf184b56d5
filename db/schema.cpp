#include "db/schema.h"

#include <fmt/format.h>

#include <cstring>
#include <set>

#include "db/store.h"
#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"

namespace sartor::db {

namespace {

// Version 1. Subjects own everything else; deleting a subject deletes its rows.
// A failed scan has no subject. Measurements are long (one row per subject and
// name); measurements_wide pivots them.
constexpr const char* kSchemaV1 = R"sql(
CREATE TABLE subjects (
  id          INTEGER PRIMARY KEY,
  external_id TEXT NOT NULL UNIQUE,
  sex         TEXT NOT NULL CHECK (sex IN ('female', 'male', 'unknown')),
  age         REAL CHECK (age IS NULL OR age >= 0),
  source      TEXT NOT NULL DEFAULT '',
  created     TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now'))
);
CREATE INDEX subjects_sex_age ON subjects(sex, age);

CREATE TABLE scans (
  id               INTEGER PRIMARY KEY,
  subject_id       INTEGER UNIQUE REFERENCES subjects(id) ON DELETE CASCADE,
  content_hash     TEXT NOT NULL UNIQUE,
  file_name        TEXT NOT NULL,
  point_count      INTEGER NOT NULL CHECK (point_count >= 0),
  units            TEXT NOT NULL,
  pipeline_version TEXT NOT NULL,
  status           TEXT NOT NULL CHECK (status IN ('ok', 'failed')),
  error            TEXT,
  created          TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  CHECK ((status = 'ok' AND subject_id IS NOT NULL AND error IS NULL) OR
         (status = 'failed' AND subject_id IS NULL AND error IS NOT NULL))
);

CREATE TABLE topologies (
  version      INTEGER PRIMARY KEY,
  name         TEXT NOT NULL,
  vertex_count INTEGER NOT NULL CHECK (vertex_count > 0),
  face_count   INTEGER NOT NULL CHECK (face_count > 0),
  faces        BLOB NOT NULL,  -- face_count x 3 little-endian int32 vertex indices
  faces_hash   TEXT NOT NULL   -- SHA-256 of faces
);

CREATE TABLE feature_models (
  subject_id       INTEGER PRIMARY KEY REFERENCES subjects(id) ON DELETE CASCADE,
  topology_version INTEGER NOT NULL REFERENCES topologies(version),
  parameters       BLOB NOT NULL   -- FeatureModel::to_vector(), little-endian float64
);

CREATE TABLE measurements (
  subject_id INTEGER NOT NULL REFERENCES subjects(id) ON DELETE CASCADE,
  name       TEXT NOT NULL,
  value      REAL NOT NULL,
  PRIMARY KEY (subject_id, name)
) WITHOUT ROWID;
CREATE INDEX measurements_name_value ON measurements(name, value);

-- The same values one row per subject (plus its sex and age), one REAL column per
-- catalogue name (added by open_store from the compiled catalogue): what the
-- queries scan, since one pass over it beats joining the long table once per name.
-- Written in the same transaction as the long rows, which stay the record.
CREATE TABLE measurement_matrix (
  subject_id INTEGER PRIMARY KEY REFERENCES subjects(id) ON DELETE CASCADE,
  sex        TEXT NOT NULL,
  age        REAL
);

CREATE TABLE meshes (
  subject_id        INTEGER PRIMARY KEY REFERENCES subjects(id) ON DELETE CASCADE,
  topology_version  INTEGER NOT NULL REFERENCES topologies(version),
  positions         BLOB NOT NULL,  -- Draco point cloud, sequential coder (vertex order kept)
  quantization_bits INTEGER NOT NULL,
  max_error_mm      REAL NOT NULL CHECK (max_error_mm <= 0.5),
  positions_hash    TEXT NOT NULL   -- SHA-256 of the decoded positions as float32
);

CREATE TABLE surrogates (
  id             INTEGER PRIMARY KEY,
  sex            TEXT NOT NULL CHECK (sex IN ('female', 'male', 'both')),
  created        TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')),
  model_json     TEXT NOT NULL CHECK (json_valid(model_json)),
  cv_report_json TEXT CHECK (cv_report_json IS NULL OR json_valid(cv_report_json))
);
CREATE INDEX surrogates_sex_created ON surrogates(sex, created);
)sql";

}  // namespace

const std::vector<Migration>& body_migrations() {
  static const std::vector<Migration> migrations = {
      {1, "bodies: subjects, scans, feature models, measurements, meshes, surrogates", kSchemaV1},
  };
  return migrations;
}

namespace {
void check_identifier(const std::string& name) {
  // Catalogue names are snake_case identifiers, so they are safe as column names.
  SARTOR_ASSERT(!name.empty() && name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") ==
                                     std::string::npos,
                "catalogue name is not a plain identifier: " + name);
}

// Add a measurement_matrix column for every catalogue name it lacks, filled from
// the long table (a catalogue that grew since the file was written).
void sync_matrix_columns(Database& db) {
  std::set<std::string> have;
  {
    Statement q = db.prepare("SELECT name FROM pragma_table_info('measurement_matrix')");
    while (q.step()) have.insert(q.column_text(0));
  }
  for (const auto& m : modeling::builtin_catalogue().measurements) {
    check_identifier(m.name);
    if (have.count(m.name)) continue;
    db.exec(fmt::format("ALTER TABLE measurement_matrix ADD COLUMN {} REAL", m.name));
    Statement fill = db.prepare(fmt::format(
        "UPDATE measurement_matrix SET {} = (SELECT value FROM measurements WHERE subject_id = "
        "measurement_matrix.subject_id AND name = ?)",
        m.name));
    fill.bind(1, m.name);
    fill.step();
  }
}

// True when measurements_wide is exactly the view wide_view_sql() makes (SQLite
// keeps a CREATE statement's text as written, without the semicolon).
bool has_current_wide_view(Database& db) {
  const std::string sql = wide_view_sql();
  const std::size_t begin = sql.find("CREATE VIEW"), end = sql.rfind(';');
  Statement q = db.prepare("SELECT sql FROM sqlite_master WHERE type = 'view' AND name = 'measurements_wide'");
  return q.step() && q.column_text(0) == sql.substr(begin, end - begin);
}
}  // namespace

std::string wide_view_sql() {
  std::string sql =
      "DROP VIEW IF EXISTS measurements_wide;\n"
      "CREATE VIEW measurements_wide AS SELECT x.subject_id, s.external_id, x.sex, x.age";
  for (const auto& m : modeling::builtin_catalogue().measurements) {
    check_identifier(m.name);
    sql += fmt::format(", x.{}", m.name);
  }
  // Driven by the matrix (every body has its row): SQLite drops the LEFT JOIN on
  // subjects' primary key when a query reads no column of it.
  sql += "\nFROM measurement_matrix x LEFT JOIN subjects s ON s.id = x.subject_id;\n";
  return sql;
}

Database open_store(const std::filesystem::path& path, const OpenOptions& opts) {
  Database db = Database::open(path, opts);
  migrate(db, body_migrations());
  // No mmap: every command is a fresh process, and a fresh mapping pays a page
  // fault per page, several times the cost of read() into SQLite's cache.
  if (db.is_read_only()) {
    // A reader cannot add the columns of measurements newer than the file.
    std::set<std::string> have;
    Statement q = db.prepare("SELECT name FROM pragma_table_info('measurement_matrix')");
    while (q.step()) have.insert(q.column_text(0));
    for (const auto& m : modeling::builtin_catalogue().measurements)
      if (!have.count(m.name))
        throw IoError(fmt::format("{}: written with an older measurement catalogue (no column {}); run a writing "
                                  "command (sartor ingest or populate) on it once to add the new measurements",
                                  db.name(), m.name));
  } else {
    Transaction tx(db);
    // The matrix and the view follow the catalogue compiled into this sartor.
    sync_matrix_columns(db);
    // Only when it differs: recreating the view changes the file, and a command
    // that then fails (a damaged body, a bad option) must leave it as it was.
    if (!has_current_wide_view(db)) db.exec(wide_view_sql());
    store_template(db);
    tx.commit();
  }
  return db;
}

}  // namespace sartor::db
