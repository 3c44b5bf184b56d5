#include "db/database.h"

#include <sqlite3.h>

#include <climits>
#include <utility>

#include <fmt/core.h>

#include "modeling/core/errors.h"

namespace sartor::db {

namespace {

// The statement's text, short and on one line, for an error message.
std::string sql_excerpt(std::string_view sql) {
  std::string out;
  bool space = false;
  for (char c : sql) {
    if (c == '\n' || c == '\r' || c == '\t' || c == ' ') {
      space = !out.empty();
      continue;
    }
    if (space) out += ' ';
    space = false;
    out += c;
    if (out.size() > 80) {
      out += "...";
      break;
    }
  }
  return out;
}

[[noreturn]] void fail(sqlite3* db, const std::string& name, std::string_view context = {}) {
  std::string msg = name + ": " + (db ? sqlite3_errmsg(db) : "out of memory");
  if (!context.empty()) msg += " (" + std::string(context) + ")";
  throw IoError(msg);
}

}  // namespace

// ---- Database -----------------------------------------------------------------

Database::Database(sqlite3* db, std::string name, bool read_only)
    : db_(db), name_(std::move(name)), is_read_only_(read_only) {}

Database::Database(Database&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)),
      name_(std::move(other.name_)),
      is_read_only_(other.is_read_only_) {}

Database& Database::operator=(Database&& other) noexcept {
  if (this != &other) {
    if (db_) sqlite3_close_v2(db_);
    db_ = std::exchange(other.db_, nullptr);
    name_ = std::move(other.name_);
    is_read_only_ = other.is_read_only_;
  }
  return *this;
}

Database::~Database() {
  // close_v2 defers the close until any statement still alive is finalized.
  if (db_) sqlite3_close_v2(db_);
}

Database Database::open(const std::filesystem::path& path, const OpenOptions& opts) {
  if (opts.read_only && opts.create)
    throw InvalidInputError("Violated constraint: OpenOptions: not both read_only and create");
  if (opts.busy_timeout.count() < 0 || opts.busy_timeout.count() > INT_MAX)
    throw InvalidInputError("Violated constraint: OpenOptions::busy_timeout >= 0");
  const std::string name = path.string();
  const bool in_memory = name == ":memory:";
  if (!in_memory && !opts.create) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      throw IoError(name + ": no such database file");
  }

  std::error_code ec;
  if (!opts.read_only && !in_memory && std::filesystem::exists(path, ec)) {
    // A file without any write permission bit is the user saying "do not change
    // this". The kernel lets root write it anyway, so the bits are honoured here.
    using std::filesystem::perms;
    const perms mode = std::filesystem::status(path, ec).permissions();
    if (!ec && (mode & (perms::owner_write | perms::group_write | perms::others_write)) == perms::none)
      throw IoError(fmt::format("{}: the database file is read-only (mode {:03o}); this command writes to "
                                "it: make the file writable, or use a command that only reads",
                                name, static_cast<unsigned>(mode) & 0777u));
  }

  int flags = opts.read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (opts.create) flags |= SQLITE_OPEN_CREATE;
  sqlite3* raw = nullptr;
  if (sqlite3_open_v2(name.c_str(), &raw, flags, nullptr) != SQLITE_OK) {
    const std::string msg = raw ? sqlite3_errmsg(raw) : "out of memory";
    sqlite3_close_v2(raw);
    throw IoError(name + ": cannot open the database: " + msg);
  }
  Database db(raw, name, opts.read_only);  // closes the handle if a step below throws
  // SQLite falls back to reading when the file cannot be opened for writing (no
  // permission for this user, an immutable file, a read-only mount); a writer
  // would then fail at its first write, so it is refused here instead.
  if (!opts.read_only && sqlite3_db_readonly(raw, "main") == 1)
    throw IoError(name + ": the database file is read-only (it cannot be opened for writing); this "
                         "command writes to it: make the file writable, or use a command that only reads");
  sqlite3_extended_result_codes(raw, 1);
  sqlite3_busy_timeout(raw, static_cast<int>(opts.busy_timeout.count()));
  db.exec("PRAGMA foreign_keys = ON");

  // Reading the schema reads the file header: a file that is not a database fails
  // here, at open, rather than at the first query.
  {
    Statement check = db.prepare("PRAGMA schema_version");
    check.step();
  }
  if (!opts.read_only) {
    // WAL lets readers (queries, exports) run while an ingest writes. The mode is
    // persistent in the file; a read-only connection uses what the file says.
    Statement wal = db.prepare("PRAGMA journal_mode = WAL");
    const std::string mode = wal.step() ? wal.column_text(0) : std::string();
    if (mode != "wal" && !(in_memory && mode == "memory"))
      throw IoError(name + ": cannot use the WAL journal (SQLite reports journal mode '" + mode +
                    "'); is the file on a network file system?");
  }
  return db;
}

void Database::exec(std::string_view sql) {
  SARTOR_ASSERT(db_, "use of a moved-from Database");
  const std::string text(sql);
  char* err = nullptr;
  if (sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = name_ + ": " + (err ? err : sqlite3_errmsg(db_));
    sqlite3_free(err);
    throw IoError(msg + " (in: " + sql_excerpt(sql) + ")");
  }
}

Statement Database::prepare(std::string_view sql) {
  SARTOR_ASSERT(db_, "use of a moved-from Database");
  sqlite3_stmt* stmt = nullptr;
  const char* tail = nullptr;
  if (sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, &tail) != SQLITE_OK)
    fail(db_, name_, "in: " + sql_excerpt(sql));
  Statement out(stmt, name_);
  if (!stmt) throw IoError(name_ + ": no SQL statement in '" + sql_excerpt(sql) + "'");
  // Only one statement is compiled; silently ignoring the rest would hide a bug.
  // What follows may still be comments or blanks, which compile to nothing.
  const std::size_t used = tail ? static_cast<std::size_t>(tail - sql.data()) : sql.size();
  if (used < sql.size()) {
    sqlite3_stmt* rest = nullptr;
    const int rc = sqlite3_prepare_v2(db_, tail, static_cast<int>(sql.size() - used), &rest, nullptr);
    sqlite3_finalize(rest);
    if (rc != SQLITE_OK || rest)
      throw IoError(name_ + ": prepare takes one SQL statement; use exec for several (in: " +
                    sql_excerpt(sql) + ")");
  }
  return out;
}

std::int64_t Database::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }

std::int64_t Database::changes() const { return sqlite3_changes64(db_); }

bool Database::in_transaction() const { return db_ && sqlite3_get_autocommit(db_) == 0; }

// ---- Statement ------------------------------------------------------------------

Statement::Statement(sqlite3_stmt* stmt, std::string db_name)
    : stmt_(stmt), db_name_(std::move(db_name)) {}

Statement::Statement(Statement&& other) noexcept
    : stmt_(std::exchange(other.stmt_, nullptr)), db_name_(std::move(other.db_name_)) {}

Statement& Statement::operator=(Statement&& other) noexcept {
  if (this != &other) {
    sqlite3_finalize(stmt_);
    stmt_ = std::exchange(other.stmt_, nullptr);
    db_name_ = std::move(other.db_name_);
  }
  return *this;
}

Statement::~Statement() { sqlite3_finalize(stmt_); }

void Statement::check_bind(int rc, int index) const {
  if (rc == SQLITE_OK) return;
  if (rc == SQLITE_RANGE)
    throw IoError(fmt::format("{}: parameter {} out of range 1..{} (in: {})", db_name_, index,
                              sqlite3_bind_parameter_count(stmt_), sql_excerpt(sql())));
  fail(sqlite3_db_handle(stmt_), db_name_, "in: " + sql_excerpt(sql()));
}

void Statement::check_column(int col) const {
  SARTOR_ASSERT(stmt_, "use of a moved-from Statement");
  SARTOR_ASSERT(col >= 0 && col < sqlite3_column_count(stmt_),
                fmt::format("column {} of {} in: {}", col, sqlite3_column_count(stmt_),
                            sql_excerpt(sql())));
}

Statement& Statement::bind(int index, double value) {
  check_bind(sqlite3_bind_double(stmt_, index, value), index);
  return *this;
}

Statement& Statement::bind(int index, std::int64_t value) {
  check_bind(sqlite3_bind_int64(stmt_, index, value), index);
  return *this;
}

Statement& Statement::bind(int index, std::string_view text) {
  check_bind(sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT,
                                 SQLITE_UTF8),
             index);
  return *this;
}

Statement& Statement::bind(int index, std::span<const std::uint8_t> blob) {
  // A null data pointer would bind NULL; a zero-length blob is a value.
  static const std::uint8_t empty = 0;
  const void* data = blob.empty() ? &empty : blob.data();
  check_bind(sqlite3_bind_blob64(stmt_, index, data, blob.size(), SQLITE_TRANSIENT), index);
  return *this;
}

Statement& Statement::bind(int index, std::nullptr_t) {
  check_bind(sqlite3_bind_null(stmt_, index), index);
  return *this;
}

int Statement::parameter_index(std::string_view name) const {
  const int index = sqlite3_bind_parameter_index(stmt_, std::string(name).c_str());
  if (index == 0)
    throw IoError(db_name_ + ": no parameter '" + std::string(name) + "' (in: " +
                  sql_excerpt(sql()) + ")");
  return index;
}

bool Statement::step() {
  SARTOR_ASSERT(stmt_, "use of a moved-from Statement");
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sqlite3* db = sqlite3_db_handle(stmt_);
  std::string msg = db_name_ + ": " + sqlite3_errmsg(db) + " (in: " + sql_excerpt(sql()) + ")";
  sqlite3_reset(stmt_);  // so the statement can be stepped again after the error
  throw IoError(msg);
}

int Statement::column_count() const { return sqlite3_column_count(stmt_); }

std::string Statement::column_name(int col) const {
  check_column(col);
  const char* n = sqlite3_column_name(stmt_, col);
  return n ? n : "";
}

bool Statement::column_is_null(int col) const {
  check_column(col);
  return sqlite3_column_type(stmt_, col) == SQLITE_NULL;
}

double Statement::column_double(int col) const {
  check_column(col);
  return sqlite3_column_double(stmt_, col);
}

std::int64_t Statement::column_int64(int col) const {
  check_column(col);
  return sqlite3_column_int64(stmt_, col);
}

int Statement::column_int(int col) const {
  check_column(col);
  return sqlite3_column_int(stmt_, col);
}

std::string Statement::column_text(int col) const {
  check_column(col);
  const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);  // after the text call, as SQLite asks
  return text ? std::string(text, static_cast<std::size_t>(n)) : std::string();
}

std::vector<std::uint8_t> Statement::column_blob(int col) const {
  check_column(col);
  const auto* data = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  return data ? std::vector<std::uint8_t>(data, data + n) : std::vector<std::uint8_t>();
}

void Statement::reset() {
  // sqlite3_reset repeats the last step's error, which step() has already thrown.
  sqlite3_reset(stmt_);
}

void Statement::clear_bindings() { sqlite3_clear_bindings(stmt_); }

std::string Statement::sql() const {
  const char* s = stmt_ ? sqlite3_sql(stmt_) : nullptr;
  return s ? s : "";
}

// ---- Transaction ----------------------------------------------------------------

Transaction::Transaction(Database& db) : db_(db) {
  // SQLite would begin it and fail only at the first write; say so up front.
  if (db_.is_read_only())
    throw IoError(db_.name() + ": opened read-only; cannot start a write transaction");
  db_.exec("BEGIN IMMEDIATE");
}

Transaction::~Transaction() {
  // SQLite may already have rolled back on its own (after SQLITE_FULL, for one),
  // hence the check; a destructor must not throw, so a failed rollback is dropped.
  if (!is_committed_ && db_.in_transaction())
    sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  SARTOR_ASSERT(!is_committed_, "Transaction committed twice");
  db_.exec("COMMIT");
  is_committed_ = true;
}

// ---- migrations -----------------------------------------------------------------

namespace {

bool has_version_table(Database& db) {
  Statement q = db.prepare(
      "SELECT count(*) FROM sqlite_schema WHERE type = 'table' AND name = 'schema_version'");
  return q.step() && q.column_int(0) > 0;
}

[[noreturn]] void refuse_newer(const Database& db, int version, int newest) {
  throw IoError(fmt::format("{}: database schema version {} is newer than this sartor ({}); "
                            "upgrade sartor",
                            db.name(), version, newest));
}

}  // namespace

int schema_version(Database& db) {
  if (!has_version_table(db)) return 0;
  Statement q = db.prepare("SELECT coalesce(max(version), 0) FROM schema_version");
  return q.step() ? q.column_int(0) : 0;
}

void migrate(Database& db, const std::vector<Migration>& migrations) {
  int previous = 0;
  for (const Migration& m : migrations) {
    if (m.version <= previous)
      throw InvalidInputError(fmt::format(
          "Violated constraint: migration versions increase from 1 (version {} '{}' after {})",
          m.version, m.name, previous));
    previous = m.version;
  }
  const int newest = migrations.empty() ? 0 : migrations.back().version;

  const int current = schema_version(db);
  if (current > newest) refuse_newer(db, current, newest);
  if (current == newest) return;
  if (db.is_read_only())
    throw IoError(fmt::format("{}: database schema version {} is older than this sartor ({}); "
                              "open it for writing once to upgrade it",
                              db.name(), current, newest));

  for (const Migration& m : migrations) {
    if (m.version <= current) continue;
    Transaction tx(db);
    // Another process may have migrated while we waited for the write lock.
    if (!has_version_table(db))
      db.exec(
          "CREATE TABLE schema_version ("
          " version INTEGER PRIMARY KEY,"
          " name TEXT NOT NULL,"
          " applied_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%SZ', 'now')))");
    const int now = schema_version(db);
    if (now > newest) refuse_newer(db, now, newest);
    if (m.version <= now) continue;
    try {
      db.exec(m.sql);
    } catch (const IoError& e) {
      throw IoError(fmt::format("{} [migration {} '{}'; the database stays at version {}]",
                                e.what(), m.version, m.name, now));
    }
    Statement record = db.prepare("INSERT INTO schema_version(version, name) VALUES (?, ?)");
    record.bind(1, m.version).bind(2, m.name);
    record.step();
    tx.commit();
  }
}

}  // namespace sartor::db
