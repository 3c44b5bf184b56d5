// Crash safety and concurrency of `sartor ingest`, for real: a batch killed with
// SIGKILL at random moments keeps every completed scan intact and no partial
// rows; rerunning it stores exactly the missing ones; two ingests on one database
// at once store every scan without a busy error reaching the user.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <set>
#include <string>
#include <thread>

#include "db/schema.h"
#include "db/store.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;

// A folder of simulated scans, made once for the whole suite.
const fs::path& scan_folder() {
  static const fs::path dir = [] {
    const fs::path base = test::scratch_dir();
    const fs::path out = base / "synth";
    const fs::path scans = base / "scans";
    fs::create_directories(scans);
    std::string err;
    EXPECT_EQ(test::run(test::sartor_binary() + " -q synth --count 6 --seed 3 --sex both --points 200000 --out " +
                            out.string(), nullptr, &err), 0) << err;
    for (const auto& e : fs::directory_iterator(out))
      if (e.path().string().ends_with(".scan.ply")) fs::copy_file(e.path(), scans / e.path().filename());
    return scans;
  }();
  return dir;
}

// Start `sartor ingest` as a child; stderr goes to `err_file`.
pid_t start_ingest(const fs::path& db, const fs::path& err_file) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string bin = test::sartor_binary();
    if (!freopen(err_file.c_str(), "w", stderr)) _exit(127);
    if (!freopen("/dev/null", "w", stdout)) _exit(127);
    execl(bin.c_str(), bin.c_str(), "-q", "ingest", scan_folder().c_str(), "--db", db.c_str(), "--jobs", "2",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

int wait_for(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

// Every stored body whole: integrity check, each mesh decodes to its hash, each
// ok scan has its subject, no subject without a scan. Returns the ok scans.
std::size_t check_store(const fs::path& path) {
  db::Database store = db::open_store(path, {.read_only = true});
  auto st = store.prepare("PRAGMA integrity_check");
  EXPECT_TRUE(st.step());
  EXPECT_EQ(st.column_text(0), "ok");
  std::size_t ok = 0;
  std::set<std::int64_t> subjects;
  for (const auto& s : db::list_scans(store, "ok")) {
    ++ok;
    EXPECT_TRUE(s.subject_id.has_value()) << s.info.file_name;
    if (!s.subject_id) continue;
    subjects.insert(*s.subject_id);
    const db::StoredBody b = db::load_body(store, *s.subject_id);  // throws on a bad hash
    EXPECT_GT(b.mesh.vertices.rows(), 0);
  }
  EXPECT_EQ(db::list_bodies(store).size(), subjects.size()) << "a subject without its scan";
  return ok;
}

TEST(CrashSafety, ingest_killed_at_random_moments_loses_nothing) {
  const std::size_t n = std::distance(fs::directory_iterator(scan_folder()), fs::directory_iterator{});
  ASSERT_EQ(n, 6u);
  const fs::path dir = test::scratch_dir();
  const fs::path db = dir / "crash.sartor", err = dir / "crash.err";
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> delay_ms(50, 1500);
  std::size_t before = 0;
  int kills = 0;
  for (int round = 0; round < 20; ++round) {
    const pid_t pid = start_ingest(db, err);
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    if (kill(pid, SIGKILL) == 0) ++kills;
    wait_for(pid);
    if (!fs::exists(db)) continue;  // killed before the database was made
    const std::size_t now = check_store(db);
    EXPECT_GE(now, before) << "round " << round << ": a stored scan was lost";
    before = now;
  }
  EXPECT_EQ(kills, 20);
  // The rerun stores exactly the missing ones.
  const pid_t pid = start_ingest(db, err);
  EXPECT_EQ(wait_for(pid), 0) << test::slurp(err);
  EXPECT_EQ(check_store(db), n);
}

TEST(Concurrency, two_ingests_on_one_database_store_every_scan) {
  const std::size_t n = std::distance(fs::directory_iterator(scan_folder()), fs::directory_iterator{});
  const fs::path dir = test::scratch_dir();
  const fs::path db = dir / "concurrent.sartor", e1 = dir / "c1.err", e2 = dir / "c2.err";
  const pid_t a = start_ingest(db, e1), b = start_ingest(db, e2);
  EXPECT_EQ(wait_for(a), 0) << test::slurp(e1);
  EXPECT_EQ(wait_for(b), 0) << test::slurp(e2);
  for (const auto& e : {e1, e2}) {
    const std::string text = test::slurp(e);
    EXPECT_EQ(text.find("locked"), std::string::npos) << text;
    EXPECT_EQ(text.find("busy"), std::string::npos) << text;
  }
  EXPECT_EQ(check_store(db), n);
}

}  // namespace
}  // namespace sartor
