#include "db/ingest.h"

#include <gtest/gtest.h>

#include <atomic>
#include <random>

#include "db/schema.h"
#include "db/store.h"
#include "modeling/core/errors.h"
#include "modeling/io/read_scan.h"
#include "tests/db/db_fixtures.h"
#include "tests/helpers.h"

namespace sartor::db {
namespace {

using namespace test_fixtures;
namespace fs = std::filesystem;
using modeling::Points;
using modeling::ScanResult;

// Stands in for process_scan: refuses clouds of fewer than 500 points, otherwise
// returns the base body with its stature set to the cloud's height.
ScanResult fake_processor(const Points& points, const std::string& name) {
  if (points.rows() < 500)
    throw InvalidInputError(name + ": " + std::to_string(points.rows()) + " points; a body scan needs at least 500");
  ScanResult r;
  r.model = base_body().model;
  r.measured = base_body().measured;
  const auto& cat = modeling::builtin_catalogue();
  r.measured.values.values[std::size_t(cat.index("stature"))] = points.col(2).maxCoeff();
  r.mesh.vertices = base_vertices();
  r.report.unit = "mm";
  return r;
}

Points cloud(int n, double height, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  Points p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << 200 * u(rng), 200 * u(rng), height * u(rng);
  p(0, 2) = height;
  return p;
}

std::int64_t count(Database& db, const std::string& sql) {
  Statement q = db.prepare(sql);
  q.step();
  return q.column_int64(0);
}

TEST(Ingest, stores_skips_and_records_failures) {
  const fs::path dir = test::scratch_dir();
  fs::create_directories(dir / "scans");
  for (int i = 0; i < 4; ++i)
    modeling::write_points_ply(dir / "scans" / ("s" + std::to_string(i) + ".ply"), cloud(800, 1600 + 10 * i, unsigned(i)));
  modeling::write_points_ply(dir / "scans" / "tiny.ply", cloud(100, 1500, 99));
  test::write_file(dir / "scans" / "broken.ply", "ply\nformat nonsense\n");
  test::write_file(dir / "scans" / "notes.md", "not a scan");  // not collected
  const auto files = collect_scan_files({(dir / "scans").string()});
  ASSERT_EQ(files.size(), 6u);

  auto db = open_store(dir / "b.sartor", {.create = true});
  std::atomic<int> events{0};
  const IngestSummary s = ingest_scans(db, files, fake_processor,
                                       {.jobs = 2, .sex = "female", .on_event = [&](const IngestEvent&) { ++events; }});
  EXPECT_EQ(s.stored, 4u);
  EXPECT_EQ(s.failed, 2u);
  EXPECT_EQ(s.skipped, 0u);
  EXPECT_EQ(events, 6);
  EXPECT_GT(s.mesh_bytes, 0u);
  EXPECT_EQ(count(db, "SELECT count(*) FROM scans WHERE status = 'ok'"), 4);
  EXPECT_EQ(count(db, "SELECT count(*) FROM scans WHERE status = 'failed'"), 2);
  const auto failed = list_scans(db, "failed");
  ASSERT_EQ(failed.size(), 2u);
  for (const auto& f : failed) {
    EXPECT_FALSE(f.error.empty());
    EXPECT_NE(f.error.find(f.info.file_name), std::string::npos) << f.error;
  }
  // Each stored body carries its own scan's values.
  const auto id = resolve_subject(db, "s2");
  EXPECT_NEAR(load_body(db, id).measurements["stature"], 1620, 1e-3);
  EXPECT_EQ(load_body(db, id).subject.sex, "female");

  // Again: the stored ones are skipped by content, the failed ones retried.
  const IngestSummary again = ingest_scans(db, files, fake_processor, {.jobs = 2});
  EXPECT_EQ(again.stored, 0u);
  EXPECT_EQ(again.skipped, 4u);
  EXPECT_EQ(again.failed, 2u);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects"), 4);
  EXPECT_EQ(count(db, "SELECT count(*) FROM scans"), 6);

  // The same content under another name is skipped; another file with a taken stem
  // gets the hash appended.
  fs::copy_file(dir / "scans" / "s0.ply", dir / "copy.ply");
  modeling::write_points_ply(dir / "s1.xyz.ply", cloud(900, 1700, 7));
  fs::create_directories(dir / "other");
  modeling::write_points_ply(dir / "other" / "s1.ply", cloud(900, 1710, 8));
  const IngestSummary more =
      ingest_scans(db, {dir / "copy.ply", dir / "other" / "s1.ply"}, fake_processor, {.jobs = 1});
  EXPECT_EQ(more.skipped, 1u);
  EXPECT_EQ(more.stored, 1u);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects WHERE external_id LIKE 's1-%'"), 1);
}

TEST(Ingest, refuses_bad_options) {
  auto db = open_store(":memory:", {.create = true});
  const std::vector<fs::path> two = {"a.ply", "b.ply"};
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { ingest_scans(db, two, fake_processor, {.subject = "x"}); },
                                                   {"--subject"}));
  EXPECT_THROW(ingest_scans(db, two, fake_processor, {.sex = "other"}), InvalidInputError);
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { collect_scan_files({"/no/such/place"}); },
                                                   {"/no/such/place"}));
}

TEST(Populate, direct_stores_synthesised_bodies_and_is_idempotent) {
  auto db = open_store(":memory:", {.create = true});
  const IngestSummary s = populate(db, {.count = 3, .seed = 4, .sex = "both", .jobs = 2, .direct = true});
  EXPECT_EQ(s.stored, 3u);
  EXPECT_EQ(s.failed, 0u);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects WHERE sex = 'female'"), 2);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects WHERE sex = 'male'"), 1);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects WHERE age IS NOT NULL"), 3);
  // Stored measurements are those of the stored model.
  const StoredBody b = load_body(db, resolve_subject(db, "synth-male-4-000000"));
  const auto m = modeling::measure(b.model).values;
  EXPECT_NEAR(b.measurements["bust_girth"], m["bust_girth"], 1e-6);
  EXPECT_NEAR(b.measurements["stature"], m["stature"], 1e-6);
  const IngestSummary again = populate(db, {.count = 4, .seed = 4, .sex = "both", .jobs = 2, .direct = true});
  EXPECT_EQ(again.skipped, 3u);
  EXPECT_EQ(again.stored, 1u);
}

TEST(Populate, scan_path_runs_the_processor_and_records_its_failures) {
  auto db = open_store(":memory:", {.create = true});
  std::atomic<int> calls{0};
  auto processor = [&](const Points& p, const std::string& name) {
    if (calls++ == 0) throw SolverError(name + ": the fit did not converge");
    return fake_processor(p, name);
  };
  const IngestSummary s =
      populate(db, {.count = 2, .seed = 9, .sex = "female", .points = 20'000, .jobs = 1, .processor = processor});
  // The refused person is recorded, and replaced by the next woman of the seed.
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(s.stored, 2u);
  EXPECT_EQ(s.failed, 1u);
  EXPECT_EQ(s.replaced, 1u);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects WHERE sex = 'female'"), 2);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects WHERE external_id = 'synth-female-9-000002'"), 1);
  ASSERT_EQ(s.failures.size(), 1u);
  EXPECT_NE(s.failures[0].message.find("did not converge"), std::string::npos);
  const auto failed = list_scans(db, "failed");
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_GE(failed[0].info.point_count, 10'000);
  // A re-run finds the same people: nothing new is stored.
  calls = 0;
  const IngestSummary again =
      populate(db, {.count = 2, .seed = 9, .sex = "female", .points = 20'000, .jobs = 1, .processor = processor});
  EXPECT_EQ(again.stored, 0u);
  EXPECT_EQ(count(db, "SELECT count(*) FROM subjects"), 2);
  // A pipeline that refuses everyone uses up the reserve (at least 4 a sex) and stops.
  auto db2 = open_store(":memory:", {.create = true});
  auto refuse = [](const Points&, const std::string& name) -> ScanResult {
    throw InvalidInputError(name + ": no neck found above the shoulders");
  };
  const IngestSummary none =
      populate(db2, {.count = 3, .seed = 9, .sex = "both", .points = 20'000, .jobs = 2, .processor = refuse});
  EXPECT_EQ(none.stored, 0u);
  EXPECT_EQ(none.replaced, 8u);
  EXPECT_EQ(none.failed, 11u);
  EXPECT_THROW(populate(db, {.count = 2, .direct = false}), InvalidInputError);  // no processor
  EXPECT_THROW(populate(db, {.count = 0, .direct = true}), InvalidInputError);
}

}  // namespace
}  // namespace sartor::db
