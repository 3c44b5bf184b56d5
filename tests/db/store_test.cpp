#include "db/store.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "db/mesh_codec.h"
#include "db/schema.h"
#include "db/sha256.h"
#include "modeling/body/template_mesh.h"
#include "modeling/core/errors.h"
#include "tests/db/db_fixtures.h"
#include "tests/helpers.h"

namespace sartor::db {
namespace {

using namespace test_fixtures;
namespace fs = std::filesystem;

std::int64_t count(Database& db, const std::string& table) {
  Statement q = db.prepare("SELECT count(*) FROM " + table);
  q.step();
  return q.column_int64(0);
}

TEST(Sha256, matches_the_fips_examples) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // Fed in uneven pieces, a million 'a's.
  Sha256 h;
  const std::string chunk(997, 'a');
  std::size_t left = 1'000'000;
  while (left) {
    const std::size_t n = std::min(left, chunk.size());
    h.update(std::string_view(chunk).substr(0, n));
    left -= n;
  }
  EXPECT_EQ(h.hex(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(MeshCodec, keeps_order_within_half_a_millimetre_under_25_kb) {
  const auto& v = base_vertices();
  const EncodedPositions e = encode_positions(v, {.max_error_mm = 0.5});
  EXPECT_LE(e.max_error_mm, 0.5);
  EXPECT_LE(e.blob.size(), 25u * 1024) << e.blob.size() << " bytes";
  const modeling::Points back = decode_positions(e.blob, e.hash, v.rows(), "test");
  ASSERT_EQ(back.rows(), v.rows());
  const double worst = (back - v).rowwise().norm().maxCoeff();
  EXPECT_LE(worst, 0.5);
  EXPECT_NEAR(worst, e.max_error_mm, 1e-3);
  // A tighter bound takes more bits and is met too.
  const EncodedPositions fine = encode_positions(v, {.max_error_mm = 0.05});
  EXPECT_GT(fine.quantization_bits, e.quantization_bits);
  EXPECT_LE((decode_positions(fine.blob, fine.hash, v.rows(), "t") - v).rowwise().norm().maxCoeff(), 0.05);
}

TEST(MeshCodec, refuses_a_damaged_blob_or_hash) {
  const auto& v = base_vertices();
  const EncodedPositions e = encode_positions(v);
  EXPECT_TRUE(test::throws_with<IoError>([&] { decode_positions(e.blob, std::string(64, '0'), v.rows(), "body 9"); },
                                         {"body 9", "hash"}));
  EXPECT_TRUE(test::throws_with<IoError>([&] { decode_positions(e.blob, e.hash, v.rows() + 1, "body 9"); },
                                         {"body 9", "vertices"}));
  std::vector<std::uint8_t> junk(100, 7);
  EXPECT_TRUE(test::throws_with<IoError>([&] { decode_positions(junk, e.hash, v.rows(), "body 9"); },
                                         {"body 9", "Draco"}));
}

TEST(Store, round_trips_a_body) {
  auto db = open_store(":memory:", {.create = true});
  NewBody in = body_with("p-1", "female", 31.5, {{"waist_girth", 777.25}, {"knee_girth", std::nan("")}});
  const std::int64_t id = add_body(db, in);
  const StoredBody out = load_body(db, id);
  EXPECT_EQ(out.subject.external_id, "p-1");
  EXPECT_EQ(out.subject.sex, "female");
  ASSERT_TRUE(out.subject.age);
  EXPECT_DOUBLE_EQ(*out.subject.age, 31.5);
  ASSERT_TRUE(out.scan);
  EXPECT_EQ(out.scan->info.content_hash, "hash-p-1");
  EXPECT_EQ(out.scan->status, "ok");
  // The stored parameters round-trip exactly: what comes back is the model that
  // its own vector rebuilds (which renormalises the frames, to the last bit),
  // and that is the body that went in to rounding.
  const Eigen::VectorXd rebuilt =
      modeling::FeatureModel::from_vector(modeling::builtin_topology(), in.model.to_vector()).to_vector();
  EXPECT_EQ((out.model.to_vector() - rebuilt).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT((out.model.to_vector() - in.model.to_vector()).cwiseAbs().maxCoeff(), 1e-9);
  const auto& cat = modeling::builtin_catalogue();
  EXPECT_DOUBLE_EQ(out.measurements["waist_girth"], 777.25);
  EXPECT_TRUE(std::isnan(out.measurements["knee_girth"]));
  EXPECT_EQ(count(db, "measurements"), std::int64_t(cat.size()) - 1);
  // The mesh: the template's faces, positions within the stated error.
  EXPECT_EQ(out.mesh.faces, modeling::BodyTemplate::builtin().faces());
  EXPECT_LE(out.mesh_max_error_mm, 0.5);
  EXPECT_LE((out.mesh.vertices - in.vertices).rowwise().norm().maxCoeff(), out.mesh_max_error_mm + 1e-6);
  EXPECT_EQ(resolve_subject(db, "p-1"), id);
  EXPECT_EQ(resolve_subject(db, std::to_string(id)), id);
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { resolve_subject(db, "nobody"); }, {"nobody"}));
  // The connectivity is stored once, not per body.
  add_body(db, body_with("p-2", "male", std::nullopt, {}));
  EXPECT_EQ(count(db, "topologies"), 1);
  EXPECT_EQ(count(db, "meshes"), 2);
}

TEST(Store, a_failed_insert_leaves_nothing_behind) {
  auto db = open_store(":memory:", {.create = true});
  add_body(db, body_with("p-1", "female", 30, {}));
  const auto before = std::vector<std::int64_t>{count(db, "subjects"), count(db, "scans"), count(db, "measurements"),
                                                count(db, "meshes"), count(db, "feature_models"), count(db, "measurement_matrix")};
  // Same subject id, new scan: refused before anything is written.
  NewBody dup = body_with("p-1", "female", 30, {});
  dup.scan.content_hash = "other";
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { add_body(db, dup); }, {"p-1", "already stored"}));
  // New subject, same scan content.
  NewBody same_scan = body_with("p-9", "female", 30, {});
  same_scan.scan.content_hash = "hash-p-1";
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { add_body(db, same_scan); }, {"already stored"}));
  // A failure half way (the mesh insert trips a CHECK after subject, scan, model and
  // measurements are in): the transaction rolls all of it back.
  PreparedBody p = prepare_body(body_with("p-3", "male", 40, {}));
  p.mesh.max_error_mm = 2.0;  // violates CHECK (max_error_mm <= 0.5)
  EXPECT_THROW(insert_body(db, p), IoError);
  const auto after = std::vector<std::int64_t>{count(db, "subjects"), count(db, "scans"), count(db, "measurements"),
                                               count(db, "meshes"), count(db, "feature_models"),
                                               count(db, "measurement_matrix")};
  EXPECT_EQ(before, after);
  EXPECT_FALSE(db.in_transaction());
}

TEST(Store, prepare_refuses_bad_bodies) {
  NewBody b = body_with("p-1", "woman", 30, {});
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { prepare_body(b); }, {"p-1", "woman"}));
  b = body_with("", "female", 30, {});
  EXPECT_THROW(prepare_body(b), InvalidInputError);
  b = body_with("p-2", "female", 30, {});
  b.vertices.conservativeResize(b.vertices.rows() - 1, 3);
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { prepare_body(b); }, {"p-2", "vertices"}));
  b = body_with("p-3", "female", 30, {});
  b.measurements.values.pop_back();
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { prepare_body(b); }, {"p-3", "measurements"}));
}

TEST(Store, records_failed_scans_and_replaces_them_on_success) {
  auto db = open_store(":memory:", {.create = true});
  const ScanInfo scan{.content_hash = "h1", .file_name = "bad.ply", .point_count = 12, .units = "mm",
                      .pipeline_version = "t"};
  EXPECT_TRUE(record_failed_scan(db, scan, "bad.ply: 12 points; a body scan needs at least 20,000"));
  auto rec = find_scan(db, "h1");
  ASSERT_TRUE(rec);
  EXPECT_EQ(rec->status, "failed");
  EXPECT_NE(rec->error.find("20,000"), std::string::npos);
  EXPECT_FALSE(rec->subject_id);
  EXPECT_TRUE(record_failed_scan(db, scan, "second reason"));
  EXPECT_EQ(find_scan(db, "h1")->error, "second reason");
  EXPECT_EQ(count(db, "scans"), 1);
  // The same content processed later: the failure is replaced by the body.
  NewBody b = body_with("p-1", "female", 30, {});
  b.scan.content_hash = "h1";
  const auto id = add_body(db, b);
  rec = find_scan(db, "h1");
  EXPECT_EQ(rec->status, "ok");
  EXPECT_EQ(rec->subject_id.value_or(0), id);
  EXPECT_FALSE(record_failed_scan(db, scan, "late failure"));
  EXPECT_EQ(find_scan(db, "h1")->status, "ok");
  EXPECT_FALSE(find_scan(db, "nope"));
}

TEST(Store, detects_a_tampered_mesh) {
  auto db = open_store(":memory:", {.create = true});
  const auto id = add_body(db, body_with("p-1", "female", 30, {}));
  // Swap in another body's blob (valid Draco, wrong hash).
  modeling::Points moved = base_vertices();
  moved.col(2).array() += 5.0;
  const EncodedPositions other = encode_positions(moved);
  Statement up = db.prepare("UPDATE meshes SET positions = ? WHERE subject_id = ?");
  up.bind(1, other.blob).bind(2, id);
  up.step();
  EXPECT_TRUE(test::throws_with<IoError>([&] { load_body(db, id); }, {"p-1", "hash"}));
}

TEST(Store, lists_bodies_with_filters) {
  auto db = open_store(":memory:", {.create = true});
  add_body(db, body_with("a", "female", 25, {{"waist_girth", 700}, {"stature", 1600}}));
  add_body(db, body_with("b", "female", 45, {{"waist_girth", 850}, {"stature", 1650}}));
  add_body(db, body_with("c", "male", 35, {{"waist_girth", 900}, {"stature", 1800}}));
  auto ids = [&](const BodyFilter& f) {
    std::string s;
    for (const auto& b : list_bodies(db, f)) s += b.subject.external_id;
    return s;
  };
  EXPECT_EQ(ids({}), "abc");
  EXPECT_EQ(ids({.sex = "female"}), "ab");
  EXPECT_EQ(ids({.age_min = 30, .age_max = 40}), "c");
  EXPECT_EQ(ids({.where = "waist_girth > 800 and stature < 1700"}), "b");
  EXPECT_EQ(ids({.where = "not (waist_girth > 800) or age >= 35"}), "abc");
  EXPECT_EQ(ids({.sex = "female", .where = "waist_girth >= 700 and age < 30"}), "a");
}

TEST(Store, keeps_surrogates) {
  auto db = open_store(":memory:", {.create = true});
  EXPECT_FALSE(get_surrogate(db, "female"));
  const auto a = put_surrogate(db, "female", R"({"version":1})", R"({"rmse_mm":3.1})");
  const auto b = put_surrogate(db, "female", R"({"version":2})");
  put_surrogate(db, "male", R"({"version":7})");
  const auto got = get_surrogate(db, "female");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->id, b);
  EXPECT_EQ(got->model_json, R"({"version":2})");
  EXPECT_EQ(got->cv_report_json, "");
  EXPECT_EQ(get_surrogate_by_id(db, a)->cv_report_json, R"({"rmse_mm":3.1})");
  EXPECT_THROW(put_surrogate(db, "female", "{not json"), InvalidInputError);
  EXPECT_THROW(put_surrogate(db, "child", "{}"), InvalidInputError);
}

TEST(Store, refuses_a_newer_database_and_migrates_a_file_once) {
  const fs::path file = test::scratch_dir() / "bodies.sartor";
  {
    auto db = open_store(file, {.create = true});
    add_body(db, body_with("p-1", "female", 30, {}));
  }
  {
    auto db = open_store(file);  // second open: no migration, data kept
    EXPECT_EQ(schema_version(db), int(body_migrations().size()));
    EXPECT_EQ(count(db, "subjects"), 1);
    // The wide view has one column per catalogue name.
    Statement q = db.prepare("SELECT * FROM measurements_wide");
    EXPECT_EQ(q.column_count(), 4 + int(modeling::builtin_catalogue().size()));
    db.exec("INSERT INTO schema_version(version, name) VALUES (99, 'future')");
  }
  EXPECT_TRUE(test::throws_with<IoError>([&] { open_store(file); }, {"bodies.sartor", "newer"}));
}

TEST(Store, adds_matrix_columns_for_a_grown_catalogue) {
  const fs::path file = test::scratch_dir() / "old.sartor";
  {
    auto db = open_store(file, {.create = true});
    add_body(db, body_with("p-1", "female", 30, {{"hip_girth", 1012.5}}));
    // As if the file came from a sartor whose catalogue had no hip_girth.
    db.exec("DROP VIEW measurements_wide; ALTER TABLE measurement_matrix DROP COLUMN hip_girth");
  }
  EXPECT_TRUE(test::throws_with<IoError>([&] { open_store(file, {.read_only = true}); }, {"old.sartor", "hip_girth"}));
  { auto db = open_store(file); }  // a writer adds the column from the long rows
  auto db = open_store(file, {.read_only = true});
  Statement q = db.prepare("SELECT hip_girth FROM measurements_wide");
  ASSERT_TRUE(q.step());
  EXPECT_DOUBLE_EQ(q.column_double(0), 1012.5);
}

}  // namespace
}  // namespace sartor::db
