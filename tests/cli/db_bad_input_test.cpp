// Damaged and protected databases through every command that opens one: a
// read-only file, a corrupted mesh blob and a database written by a newer
// sartor. A refusal must be exit code 1 (not a crash, not a usage error) with a
// message naming the file and the problem, and no output file; refused or not,
// the database must stay byte for byte as it was, with `PRAGMA integrity_check`
// ok. A read-only file must still serve every command that only reads.
//
// Every command that takes --db is one row of kCommands: a new one (such as
// `sartor report --db`) is one more row.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "db/database.h"
#include "db/schema.h"
#include "db/sha256.h"
#include "db/store.h"
#include "modeling/core/catalogue.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;

// ---- the commands ------------------------------------------------------------------

struct DbCommand {
  const char* name;
  // Its arguments after `sartor -q`: {db} is the database, {id} a stored body's
  // external id, {out} a fresh empty folder, {scan} a scan file, {tape} stature and
  // hip-girth flags a stored surrogate can build a body from.
  const char* args;
  bool writes;      // changes the database: must refuse a read-only file
  bool loads_body;  // decodes a stored body's mesh: must refuse a damaged one
};

const std::vector<DbCommand> kCommands = {
    {"ingest", "ingest {scan} --db {db}", true, false},
    {"populate", "populate --count 1 --seed 77 --direct --jobs 1 --db {db}", true, false},
    {"train --db", "train --db {db} --sex female --folds 0 -j 1", true, true},
    {"stats", "stats stature hip_girth --json --db {db}", false, false},
    {"hist", "hist stature --bin 50 --json --db {db} --svg {out}/h.svg", false, false},
    {"crosstab", "crosstab stature hip_girth --bins 50,50 --json --db {db}", false, false},
    {"sizes", "sizes --preset womens-dress --cover 0.5 --json --db {db} --export-representatives {out}", false,
     false},
    {"nearest", "nearest --stature 1650 --hip-girth 1000 -k 2 --json --db {db}", false, false},
    {"sql", "sql \"SELECT count(*) AS n FROM subjects\" --json --db {db}", false, false},
    {"export glb", "export {id} --db {db} --format glb -o {out}/b.glb", false, true},
    {"export smis", "export {id} --db {db} -o {out}/b.smis", false, true},
    {"generate --db", "generate --db {db} --sex female {tape} --json -o {out}/g.obj", false, false},
    {"garment --body", "garment --body {id} --db {db} --type skirt -o {out}/garment", false, true},
    {"garment --db", "garment --db {db} --sex female {tape} --type skirt -o {out}/garment", false, false},
    {"report", "report --db {db} -o {out}/report.html", false, false},
};

// A command's run and the folder it was given for {out}.
struct Outcome : test::RunResult {
  fs::path out;
};

// ---- the database, once per suite ------------------------------------------------------

// Ten women stored without scans and a surrogate trained on them: every command
// above has something to work on.
class DbBadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::scratch_dir());
    const fs::path db = *dir_ / "base.sartor";
    const test::RunResult pop = test::sartor("-q populate --count 10 --seed 5 --direct --sex female --jobs 2 --db " +
                                             test::quote(db));
    ASSERT_EQ(pop.code, 0) << pop.err;
    const test::RunResult train = test::sartor("-q train --db " + test::quote(db) + " --sex female --folds 0 -j 2");
    ASSERT_EQ(train.code, 0) << train.err;
    db::Database store = db::open_store(db, {.read_only = true});
    const db::StoredBody body = db::load_body(store, 1);
    id_ = new std::string(body.subject.external_id);
    const auto& cat = modeling::builtin_catalogue();
    tape_ = new std::string(
        fmt::format("--stature {:.0f} --hip-girth {:.0f}", body.measurements.values[std::size_t(cat.find("stature"))],
                    body.measurements.values[std::size_t(cat.find("hip_girth"))]));
    test::write_file(*dir_ / "ten.xyz", "0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 1 0\n1 0 1\n0 1 1\n1 1 1\n2 0 0\n0 2 0\n");
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete id_;
    delete tape_;
  }

  // A fresh copy of the suite's database.
  static fs::path copy_of_base(const std::string& name) {
    const fs::path to = test::scratch_dir() / name;
    fs::copy_file(*dir_ / "base.sartor", to);
    return to;
  }

  // `sartor -q ARGS` with the placeholders filled; {out} is a new empty folder.
  static Outcome run(const DbCommand& c, const fs::path& db) {
    const fs::path out = test::scratch_dir();
    std::string args = c.args;
    const std::vector<std::pair<std::string, std::string>> fill = {
        {"{db}", test::quote(db)},           {"{id}", test::quote(*id_)}, {"{out}", test::quote(out)},
        {"{scan}", test::quote(*dir_ / "ten.xyz")}, {"{tape}", *tape_}};
    for (const auto& [key, value] : fill)
      for (std::size_t at = args.find(key); at != std::string::npos; at = args.find(key, at + value.size()))
        args.replace(at, key.size(), value);
    Outcome o;
    static_cast<test::RunResult&>(o) = test::sartor("-q " + args);
    o.out = out;
    return o;
  }

  static fs::path* dir_;
  static std::string* id_;
  static std::string* tape_;
};

fs::path* DbBadInput::dir_ = nullptr;
std::string* DbBadInput::id_ = nullptr;
std::string* DbBadInput::tape_ = nullptr;

std::string file_hash(const fs::path& p) { return db::sha256_hex(test::slurp(p)); }

std::string integrity(const fs::path& p) {
  db::Database d = db::Database::open(p, {.read_only = true});
  db::Statement q = d.prepare("PRAGMA integrity_check");
  return q.step() ? q.column_text(0) : "no answer";
}

::testing::AssertionResult unchanged(const fs::path& db, const std::string& before) {
  const std::string after = file_hash(db);
  if (after != before)
    return ::testing::AssertionFailure() << db << " changed: SHA-256 " << before << " -> " << after;
  // A write that reached only the WAL would leave the main file as it was.
  const fs::path wal = db.string() + "-wal";
  if (fs::exists(wal) && fs::file_size(wal) > 0)
    return ::testing::AssertionFailure() << wal << " holds " << fs::file_size(wal) << " bytes";
  const std::string check = integrity(db);
  if (check != "ok") return ::testing::AssertionFailure() << "integrity_check: " << check;
  return ::testing::AssertionSuccess();
}

// Exit code 1, a message holding the file and each of `parts`, and nothing written.
::testing::AssertionResult refused(const Outcome& r, const fs::path& db,
                                   const std::vector<std::string>& parts) {
  if (r.code != 1) return ::testing::AssertionFailure() << "exit code " << r.code << ", stderr: " << r.err;
  for (const std::string& part : parts)
    if (r.err.find(part) == std::string::npos)
      return ::testing::AssertionFailure() << "stderr lacks \"" << part << "\": " << r.err;
  if (r.err.find(db.string()) == std::string::npos)
    return ::testing::AssertionFailure() << "stderr does not name " << db << ": " << r.err;
  if (!fs::is_empty(r.out)) return ::testing::AssertionFailure() << "refused, but wrote into " << r.out;
  return ::testing::AssertionSuccess() << r.err;
}

// ---- a read-only database ---------------------------------------------------------------

// What makes a file read-only for sartor. The suite runs as root, and the kernel
// lets root write a mode-0444 file, so chmod alone proves nothing about the
// kernel; sartor itself honours it: Database::open refuses to open for writing a
// file with no write permission bit (for anyone), and refuses any file SQLite
// could only open for reading (an ordinary user without permission, an immutable
// file, a read-only mount). Commands that only read open with SQLITE_OPEN_READONLY
// and so work on either.
void check_read_only(const DbCommand& c, const fs::path& db, const Outcome& r, const std::string& before) {
  SCOPED_TRACE(c.name);
  if (c.writes)
    EXPECT_TRUE(refused(r, db, {"read-only"}));
  else
    EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(unchanged(db, before));
}

TEST_F(DbBadInput, a_mode_0444_database_serves_readers_and_refuses_writers) {
  const fs::path db = copy_of_base("readonly.sartor");
  fs::permissions(db, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  const std::string before = file_hash(db);
  for (const DbCommand& c : kCommands) check_read_only(c, db, run(c, db), before);
}

// An immutable file (chattr +i) cannot be opened for writing even by root: the
// kernel's own read-only, the same as a read-only mount. Skipped where chattr or
// the capability to use it is missing.
TEST_F(DbBadInput, an_immutable_database_serves_readers_and_refuses_writers) {
  const fs::path db = copy_of_base("immutable.sartor");
  if (std::system(("chattr +i " + test::quote(db) + " 2>/dev/null").c_str()) != 0)
    GTEST_SKIP() << "chattr +i is not available here";
  struct Unlock {
    fs::path p;
    ~Unlock() { (void)std::system(("chattr -i " + test::quote(p)).c_str()); }
  } unlock{db};
  const std::string before = file_hash(db);
  for (const DbCommand& c : kCommands) check_read_only(c, db, run(c, db), before);
}

// ---- a corrupted mesh blob ------------------------------------------------------------------

// Replace body 1's stored mesh: `how` "flip" changes bytes in the middle (it still
// decodes, to other positions), "truncate" keeps half of it (it does not decode).
void damage_mesh(const fs::path& file, const std::string& how) {
  db::Database d = db::Database::open(file);
  std::vector<std::uint8_t> blob;
  {
    db::Statement q = d.prepare("SELECT positions FROM meshes WHERE subject_id = 1");
    ASSERT_TRUE(q.step());
    blob = q.column_blob(0);
  }
  ASSERT_GT(blob.size(), 100u);
  if (how == "flip") {
    for (std::size_t i = blob.size() / 2; i < blob.size() / 2 + 8; ++i) blob[i] ^= 0x5a;
  } else {
    blob.resize(blob.size() / 2);
  }
  db::Statement u = d.prepare("UPDATE meshes SET positions = ? WHERE subject_id = 1");
  u.bind(1, blob);
  u.step();
  ASSERT_EQ(d.changes(), 1);
}

void check_damaged(const DbCommand& c, const fs::path& db, const Outcome& r, const std::string& before,
                   const std::string& body) {
  SCOPED_TRACE(c.name);
  if (c.loads_body)
    EXPECT_TRUE(refused(r, db, {body, "mesh"}));
  else
    EXPECT_EQ(r.code, 0) << r.err;  // the queries read measurements, not meshes
  EXPECT_TRUE(unchanged(db, before));
}

TEST_F(DbBadInput, a_corrupted_mesh_blob_is_refused_by_every_command_that_decodes_it) {
  const std::string body = "body 1 (" + *id_ + ")";
  for (const std::string how : {"flip", "truncate"}) {
    SCOPED_TRACE(how);
    const fs::path db = copy_of_base(how + ".sartor");
    damage_mesh(db, how);
    const std::string before = file_hash(db);
    for (const DbCommand& c : kCommands) {
      // Only commands that read: a writer that does not decode meshes would
      // rightly change the file. (train --db reads every body before it writes.)
      if (c.writes && !c.loads_body) continue;
      // The queries do not depend on how the mesh is damaged: once is enough.
      if (!c.loads_body && how != "flip") continue;
      const Outcome r = run(c, db);
      check_damaged(c, db, r, before, body);
      if (how == "flip" && c.loads_body) {
        EXPECT_NE(r.err.find("hash"), std::string::npos) << r.err;
      }
    }
  }
}

// ---- a database from a newer sartor -----------------------------------------------------------

TEST_F(DbBadInput, a_database_from_a_newer_sartor_is_refused_by_every_command) {
  const fs::path db = copy_of_base("newer.sartor");
  const int ours = db::body_migrations().back().version;
  {
    db::Database d = db::Database::open(db);
    db::Statement q = d.prepare("INSERT INTO schema_version(version, name) VALUES (?, 'from a newer sartor')");
    q.bind(1, ours + 1);
    q.step();
  }
  const std::string before = file_hash(db);
  const std::string says = fmt::format("database schema version {} is newer than this sartor ({})", ours + 1, ours);
  for (const DbCommand& c : kCommands) {
    SCOPED_TRACE(c.name);
    EXPECT_TRUE(refused(run(c, db), db, {says, "upgrade sartor"}));
    EXPECT_TRUE(unchanged(db, before));
  }
}

}  // namespace
}  // namespace sartor
