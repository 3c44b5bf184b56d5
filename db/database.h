#pragma once
/// \file An open SQLite database: the connection, prepared statements, transactions,
/// and the schema migration runner.
///
/// \code
///   auto db = sartor::db::Database::open("survey.sartor", {.create = true});
///   sartor::db::migrate(db, migrations);
///   sartor::db::Transaction tx(db);
///   auto insert = db.prepare("INSERT INTO person(id, stature_mm) VALUES (?, ?)");
///   insert.bind(1, "p-0001").bind(2, 1628.0);
///   insert.step();
///   tx.commit();
/// \endcode
///
/// Every failure is an IoError whose message names the database file and gives
/// SQLite's own message ("survey.sartor: UNIQUE constraint failed: person.id").
/// A Database and its Statements belong to one thread at a time.

#include <chrono>
#include <concepts>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace sartor::db {

/// How to open a database.
struct OpenOptions {
  bool read_only = false;  ///< open for reading only; any write fails with IoError
  bool create = false;     ///< create the file when it is absent (not with read_only)
  /// How long to wait for another connection's lock before failing with "database is
  /// locked"; 0 fails at once.
  std::chrono::milliseconds busy_timeout{10'000};
};

class Statement;

/// An open SQLite connection, closed on destruction. Writable connections use the
/// WAL journal (readers never block the writer); every connection enforces foreign
/// keys and waits `busy_timeout` for locks.
class Database {
 public:
  /// \brief Open (or with `create`, create) a database file; ":memory:" opens a
  /// private in-memory database.
  /// \throw InvalidInputError for read_only together with create, or a negative timeout.
  /// \throw IoError when the file is absent (without create), is not a database, or
  /// cannot be opened; and, unless read_only, when the file is read-only: it has no
  /// write permission bit (refused even for root, whom the kernel would let write
  /// it) or SQLite can only open it for reading (no permission, an immutable file,
  /// a read-only mount).
  static Database open(const std::filesystem::path& path, const OpenOptions& opts = {});

  Database(Database&& other) noexcept;
  Database& operator=(Database&& other) noexcept;
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  ~Database();

  /// \brief Run one or more SQL statements that take no parameters and return no
  /// rows of interest. \throw IoError naming the file.
  void exec(std::string_view sql);

  /// \brief Compile one SQL statement. \throw IoError naming the file.
  Statement prepare(std::string_view sql);

  /// Rowid of the last successful INSERT on this connection.
  std::int64_t last_insert_rowid() const;
  /// Rows changed by the last INSERT, UPDATE or DELETE.
  std::int64_t changes() const;
  /// The path as given to open(), used in every error message.
  const std::string& name() const { return name_; }
  bool is_read_only() const { return is_read_only_; }
  /// True inside an explicit transaction (BEGIN ... COMMIT/ROLLBACK).
  bool in_transaction() const;
  /// The raw connection, for the few callers that need the SQLite C API directly.
  sqlite3* handle() const { return db_; }

 private:
  Database(sqlite3* db, std::string name, bool read_only);
  sqlite3* db_ = nullptr;
  std::string name_;
  bool is_read_only_ = false;
};

/// A compiled SQL statement, finalized on destruction; it must not outlive its
/// Database. Parameters are numbered from 1 (SQLite's convention), result columns
/// from 0.
class Statement {
 public:
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  ~Statement();

  /// \brief Bind parameter `index` (from 1). Each returns *this for chaining.
  /// \throw IoError for an index out of range.
  Statement& bind(int index, double value);
  Statement& bind(int index, std::int64_t value);
  /// Any other integer type (int, std::size_t, bool, ...) binds as a 64-bit integer.
  template <std::integral T>
  Statement& bind(int index, T value) {
    return bind(index, static_cast<std::int64_t>(value));
  }
  /// Text, copied by SQLite (UTF-8).
  Statement& bind(int index, std::string_view text);
  Statement& bind(int index, const std::string& text) { return bind(index, std::string_view(text)); }
  Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  /// A blob, copied by SQLite; an empty span binds a zero-length blob, not NULL.
  Statement& bind(int index, std::span<const std::uint8_t> blob);
  Statement& bind(int index, const std::vector<std::uint8_t>& blob) {
    return bind(index, std::span<const std::uint8_t>(blob));
  }
  Statement& bind(int index, std::nullptr_t);
  Statement& bind_null(int index) { return bind(index, nullptr); }

  /// \brief Index of a named parameter (":name", "@name" or "$name").
  /// \throw IoError when the statement has no such parameter.
  int parameter_index(std::string_view name) const;

  /// \brief Run to the next result row. \return true when a row is available,
  /// false when the statement has finished. \throw IoError naming the file.
  bool step();

  /// Number of result columns.
  int column_count() const;
  /// Name of result column `col` (from 0).
  std::string column_name(int col) const;
  /// True when column `col` of the current row is NULL.
  bool column_is_null(int col) const;
  double column_double(int col) const;
  std::int64_t column_int64(int col) const;
  int column_int(int col) const;
  /// The column as UTF-8 text ("" for NULL).
  std::string column_text(int col) const;
  /// The column as bytes (empty for NULL).
  std::vector<std::uint8_t> column_blob(int col) const;

  /// Make the statement ready to step again from the start; bindings are kept.
  void reset();
  /// Set every parameter back to NULL.
  void clear_bindings();
  /// The statement's SQL text.
  std::string sql() const;

 private:
  friend class Database;
  Statement(sqlite3_stmt* stmt, std::string db_name);
  void check_bind(int rc, int index) const;
  void check_column(int col) const;
  sqlite3_stmt* stmt_ = nullptr;
  std::string db_name_;
};

/// A write transaction (BEGIN IMMEDIATE: it takes the write lock at once, waiting up
/// to the busy timeout), rolled back on destruction unless committed.
class Transaction {
 public:
  /// \throw IoError when the database is read-only, the lock cannot be taken within
  /// the busy timeout, or a transaction is already open.
  explicit Transaction(Database& db);
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction();
  /// \brief Make the changes durable. \pre not yet committed. \throw IoError on
  /// failure, after which the destructor rolls back.
  void commit();

 private:
  Database& db_;
  bool is_committed_ = false;
};

/// One step of a database schema.
struct Migration {
  int version = 0;   ///< 1, 2, 3, ...: strictly increasing along a migration list
  std::string name;  ///< a short description, recorded in the schema_version table
  std::string sql;   ///< the statements to run, without BEGIN/COMMIT
};

/// \brief The schema version of a database: the highest migration applied, 0 for a
/// database without a schema_version table. \throw IoError naming the file.
int schema_version(Database& db);

/// \brief Bring a database's schema up to the newest of `migrations`: each missing
/// migration runs in its own transaction, in version order, and is recorded in the
/// schema_version table (version, name, applied_at). Applying twice is a no-op;
/// concurrent runs are safe (the version is re-read under the write lock).
/// \pre `migrations` has strictly increasing versions, all >= 1.
/// \throw InvalidInputError when the list breaks the precondition.
/// \throw IoError when the database is newer than the newest migration known
/// ("survey.sartor: database schema version 7 is newer than this sartor (5); upgrade
/// sartor"), when a read-only database needs migrations, or when a migration fails
/// (it is rolled back and the database stays at the previous version).
void migrate(Database& db, const std::vector<Migration>& migrations);

}  // namespace sartor::db
