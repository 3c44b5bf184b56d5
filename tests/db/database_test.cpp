#include "db/database.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "modeling/core/errors.h"
#include "tests/helpers.h"

namespace sartor::db {
namespace {

std::int64_t count_rows(Database& db, const std::string& table) {
  Statement q = db.prepare("SELECT count(*) FROM " + table);
  EXPECT_TRUE(q.step());
  return q.column_int64(0);
}

std::string pragma_text(Database& db, const std::string& pragma) {
  Statement q = db.prepare("PRAGMA " + pragma);
  return q.step() ? q.column_text(0) : std::string();
}

// Four migrations, each depending on the ones before.
std::vector<Migration> test_migrations(int up_to) {
  std::vector<Migration> all = {
      {1, "people", "CREATE TABLE person (id TEXT PRIMARY KEY, stature_mm REAL NOT NULL);"},
      {2, "sex", "ALTER TABLE person ADD COLUMN sex TEXT NOT NULL DEFAULT 'female';"},
      {3, "seed people",
       "INSERT INTO person(id, stature_mm, sex) VALUES ('a', 1600, 'female');\n"
       "INSERT INTO person(id, stature_mm, sex) VALUES ('b', 1750, 'male');"},
      {5, "measurements",
       "CREATE TABLE measurement (person TEXT NOT NULL REFERENCES person(id),"
       " name TEXT NOT NULL, value REAL NOT NULL);"},
      {6, "waist index", "CREATE INDEX measurement_name ON measurement(name);"},
      {7, "notes", "CREATE TABLE note (text TEXT);"},
  };
  std::vector<Migration> out;
  for (const auto& m : all)
    if (m.version <= up_to) out.push_back(m);
  return out;
}

TEST(Database, open_needs_create_for_a_new_file) {
  const auto file = test::scratch_dir() / "new.sartor";
  try {
    Database::open(file);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("new.sartor"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(file));
  { auto db = Database::open(file, {.create = true}); }
  EXPECT_TRUE(std::filesystem::exists(file));
  EXPECT_NO_THROW(Database::open(file));
  EXPECT_THROW(Database::open(file, {.read_only = true, .create = true}), InvalidInputError);
}

TEST(Database, uses_wal_foreign_keys_and_the_busy_timeout) {
  const auto file = test::scratch_dir() / "wal.sartor";
  auto db = Database::open(file, {.create = true});
  EXPECT_EQ(pragma_text(db, "journal_mode"), "wal");
  EXPECT_EQ(pragma_text(db, "foreign_keys"), "1");
  EXPECT_EQ(pragma_text(db, "busy_timeout"), "10000");
  auto quick = Database::open(file, {.busy_timeout = std::chrono::milliseconds(250)});
  EXPECT_EQ(pragma_text(quick, "busy_timeout"), "250");
  EXPECT_EQ(pragma_text(quick, "journal_mode"), "wal");

  db.exec(
      "CREATE TABLE parent (id INTEGER PRIMARY KEY);"
      "CREATE TABLE child (parent INTEGER NOT NULL REFERENCES parent(id));");
  EXPECT_THROW(db.exec("INSERT INTO child VALUES (42)"), IoError);
  db.exec("INSERT INTO parent VALUES (42); INSERT INTO child VALUES (42);");
  EXPECT_EQ(count_rows(db, "child"), 1);
}

TEST(Database, binds_and_reads_every_type) {
  auto db = Database::open(test::scratch_dir() / "types.sartor", {.create = true});
  db.exec("CREATE TABLE t (d REAL, i INTEGER, s TEXT, b BLOB, n TEXT)");
  const std::vector<std::uint8_t> blob = {0, 1, 2, 255, 0, 7};
  Statement insert = db.prepare("INSERT INTO t VALUES (?, ?, ?, ?, ?)");
  insert.bind(1, 1628.25).bind(2, std::int64_t{1} << 40).bind(3, std::string("caf\xc3\xa9\0x", 7))
      .bind(4, blob).bind_null(5);
  EXPECT_FALSE(insert.step());
  EXPECT_EQ(db.changes(), 1);
  EXPECT_EQ(db.last_insert_rowid(), 1);
  insert.reset();
  insert.clear_bindings();
  insert.bind(1, 2.5f).bind(2, 7).bind(3, "text").bind(4, std::vector<std::uint8_t>{}).bind(5, nullptr);
  EXPECT_FALSE(insert.step());
  EXPECT_THROW(insert.bind(6, 1), IoError);

  Statement q = db.prepare("SELECT d, i, s, b, n FROM t ORDER BY rowid");
  ASSERT_EQ(q.column_count(), 5);
  EXPECT_EQ(q.column_name(2), "s");
  ASSERT_TRUE(q.step());
  EXPECT_DOUBLE_EQ(q.column_double(0), 1628.25);
  EXPECT_EQ(q.column_int64(1), std::int64_t{1} << 40);
  EXPECT_EQ(q.column_text(2), std::string("caf\xc3\xa9\0x", 7));
  EXPECT_EQ(q.column_blob(3), blob);
  EXPECT_TRUE(q.column_is_null(4));
  EXPECT_EQ(q.column_text(4), "");
  ASSERT_TRUE(q.step());
  EXPECT_DOUBLE_EQ(q.column_double(0), 2.5);
  EXPECT_EQ(q.column_int(1), 7);
  EXPECT_EQ(q.column_text(2), "text");
  EXPECT_FALSE(q.column_is_null(3));  // a zero-length blob is a value
  EXPECT_TRUE(q.column_blob(3).empty());
  EXPECT_FALSE(q.step());

  Statement named = db.prepare("SELECT count(*) FROM t WHERE i = :i");
  named.bind(named.parameter_index(":i"), 7);
  ASSERT_TRUE(named.step());
  EXPECT_EQ(named.column_int(0), 1);
  EXPECT_THROW(named.parameter_index(":nope"), IoError);
}

TEST(Database, errors_name_the_file_and_sqlite_message) {
  auto db = Database::open(test::scratch_dir() / "errors.sartor", {.create = true});
  try {
    db.prepare("SELEC 1");
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("errors.sartor"), std::string::npos) << msg;
    EXPECT_NE(msg.find("syntax error"), std::string::npos) << msg;
  }
  EXPECT_THROW(db.prepare("SELECT 1; SELECT 2"), IoError);
  EXPECT_NO_THROW(db.prepare("SELECT 1; -- a comment"));
  db.exec("CREATE TABLE u (k TEXT PRIMARY KEY)");
  Statement insert = db.prepare("INSERT INTO u VALUES (?)");
  insert.bind(1, "x");
  insert.step();
  insert.reset();
  try {
    insert.step();
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("UNIQUE"), std::string::npos) << e.what();
  }
}

TEST(Database, refuses_a_file_that_is_not_a_database) {
  const auto file = test::scratch_dir() / "text.sartor";
  std::ofstream(file) << "this is not an SQLite database, just some text padding it out\n";
  try {
    Database::open(file);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("text.sartor"), std::string::npos) << e.what();
  }
}

TEST(Transaction, rollback_on_exception_leaves_no_rows) {
  auto db = Database::open(test::scratch_dir() / "tx.sartor", {.create = true});
  db.exec("CREATE TABLE t (x INTEGER)");
  try {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (1); INSERT INTO t VALUES (2);");
    EXPECT_TRUE(db.in_transaction());
    throw std::runtime_error("interrupted");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(db.in_transaction());
  EXPECT_EQ(count_rows(db, "t"), 0);
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (3)");
    tx.commit();
  }
  EXPECT_EQ(count_rows(db, "t"), 1);
  {
    Transaction tx(db);
    EXPECT_THROW(Transaction nested(db), IoError);
    db.exec("INSERT INTO t VALUES (4)");
  }  // not committed
  EXPECT_EQ(count_rows(db, "t"), 1);
}

TEST(Transaction, waits_for_the_busy_timeout_then_fails_while_readers_still_read) {
  const auto file = test::scratch_dir() / "lock.sartor";
  auto writer = Database::open(file, {.create = true});
  writer.exec("CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1);");
  auto other = Database::open(file, {.busy_timeout = std::chrono::milliseconds(100)});
  Transaction tx(writer);
  writer.exec("INSERT INTO t VALUES (2)");
  EXPECT_THROW(Transaction second(other), IoError);
  EXPECT_EQ(count_rows(other, "t"), 1);  // WAL: the reader sees the last commit
  tx.commit();
  EXPECT_EQ(count_rows(other, "t"), 2);
}

TEST(Database, read_only_open_cannot_write) {
  const auto file = test::scratch_dir() / "ro.sartor";
  {
    auto db = Database::open(file, {.create = true});
    db.exec("CREATE TABLE t (x INTEGER); INSERT INTO t VALUES (1);");
  }
  auto ro = Database::open(file, {.read_only = true});
  EXPECT_TRUE(ro.is_read_only());
  EXPECT_EQ(count_rows(ro, "t"), 1);
  try {
    ro.exec("INSERT INTO t VALUES (2)");
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("ro.sartor"), std::string::npos) << msg;
    EXPECT_NE(msg.find("readonly"), std::string::npos) << msg;
  }
  Statement insert = ro.prepare("INSERT INTO t VALUES (3)");
  EXPECT_THROW(insert.step(), IoError);
  EXPECT_THROW(Transaction tx(ro), IoError);
  EXPECT_EQ(count_rows(ro, "t"), 1);
}

TEST(Migrate, applies_in_order_and_is_idempotent) {
  const auto file = test::scratch_dir() / "migrate.sartor";
  auto db = Database::open(file, {.create = true});
  EXPECT_EQ(schema_version(db), 0);
  migrate(db, test_migrations(3));
  EXPECT_EQ(schema_version(db), 3);
  EXPECT_EQ(count_rows(db, "person"), 2);
  migrate(db, test_migrations(3));  // nothing to do
  EXPECT_EQ(count_rows(db, "person"), 2);
  EXPECT_EQ(count_rows(db, "schema_version"), 3);

  migrate(db, test_migrations(6));  // only 5 and 6 run
  EXPECT_EQ(schema_version(db), 6);
  EXPECT_EQ(count_rows(db, "person"), 2);
  Statement q = db.prepare("SELECT version, name FROM schema_version ORDER BY version");
  std::vector<int> versions;
  while (q.step()) versions.push_back(q.column_int(0));
  EXPECT_EQ(versions, (std::vector<int>{1, 2, 3, 5, 6}));
  migrate(db, test_migrations(6));
  EXPECT_EQ(count_rows(db, "schema_version"), 5);

  // The schema is usable as migrated (and foreign keys hold).
  EXPECT_THROW(db.exec("INSERT INTO measurement VALUES ('nobody', 'waist', 700)"), IoError);
  db.exec("INSERT INTO measurement VALUES ('a', 'waist', 700)");

  // A reopened database knows its version.
  auto again = Database::open(file);
  EXPECT_EQ(schema_version(again), 6);
  auto ro = Database::open(file, {.read_only = true});
  EXPECT_NO_THROW(migrate(ro, test_migrations(6)));
  EXPECT_THROW(migrate(ro, test_migrations(7)), IoError);  // needs writing
}

TEST(Migrate, a_failing_migration_is_rolled_back) {
  auto db = Database::open(test::scratch_dir() / "fail.sartor", {.create = true});
  auto migrations = test_migrations(2);
  migrations.push_back({3, "half broken",
                        "INSERT INTO person(id, stature_mm) VALUES ('c', 1700);\n"
                        "INSERT INTO nowhere VALUES (1);"});
  try {
    migrate(db, migrations);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("fail.sartor"), std::string::npos) << msg;
    EXPECT_NE(msg.find("migration 3"), std::string::npos) << msg;
  }
  EXPECT_EQ(schema_version(db), 2);
  EXPECT_EQ(count_rows(db, "person"), 0);
  EXPECT_FALSE(db.in_transaction());
}

TEST(Migrate, refuses_a_database_newer_than_this_sartor) {
  const auto file = test::scratch_dir() / "newer.sartor";
  {
    auto db = Database::open(file, {.create = true});
    migrate(db, test_migrations(7));
  }
  auto db = Database::open(file);
  try {
    migrate(db, test_migrations(5));
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("newer.sartor"), std::string::npos) << msg;
    EXPECT_NE(msg.find("database schema version 7 is newer than this sartor (5); upgrade sartor"),
              std::string::npos)
        << msg;
  }
  EXPECT_EQ(schema_version(db), 7);
}

TEST(Migrate, rejects_a_list_whose_versions_do_not_increase) {
  auto db = Database::open(":memory:");
  EXPECT_EQ(pragma_text(db, "journal_mode"), "memory");
  EXPECT_THROW(migrate(db, {{1, "a", "SELECT 1"}, {1, "b", "SELECT 1"}}), InvalidInputError);
  EXPECT_THROW(migrate(db, {{0, "zero", "SELECT 1"}}), InvalidInputError);
  EXPECT_NO_THROW(migrate(db, {}));
  EXPECT_EQ(schema_version(db), 0);
}

}  // namespace
}  // namespace sartor::db
