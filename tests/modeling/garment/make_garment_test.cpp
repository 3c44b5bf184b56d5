#include "modeling/garment/make_garment.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <numbers>
#include <set>
#include <tuple>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/body/check_mesh.h"
#include "modeling/body/measure.h"
#include "modeling/core/errors.h"
#include "modeling/core/section_geometry.h"
#include "modeling/garment/triangulate.h"
#include "modeling/io/model_io.h"
#include "tests/helpers.h"
#include "tests/modeling/garment/garment_fixture.h"

namespace sartor::modeling {
namespace {

const Garment& dress() {
  static const Garment g = make_garment(test::garment_test_body(), {.type = GarmentType::dress});
  return g;
}

const GarmentPiece& piece(const Garment& g, const std::string& name) {
  for (const auto& p : g.pieces)
    if (p.name == name) return p;
  throw std::runtime_error("no piece " + name);
}

TEST(MakeGarment, girths_are_body_girth_plus_ease_within_2_mm) {
  const Garment& g = dress();
  const BodyMeasurement m = measure(test::garment_test_body());
  ASSERT_EQ(g.girths.size(), 3u);
  const std::map<std::string, double> ease{{"bust", 80}, {"waist", 60}, {"hip", 60}};
  for (const auto& c : g.girths) {
    EXPECT_NEAR(c.body, m.values[c.level + "_girth"], 1e-6) << c.level;
    EXPECT_DOUBLE_EQ(c.ease, ease.at(c.level));
    EXPECT_NEAR(c.garment, c.body + c.ease, 2.0) << c.level;
  }
}

TEST(MakeGarment, ease_per_zone_reaches_the_garment) {
  const Garment g =
      make_garment(test::garment_test_body(),
                   {.type = GarmentType::skirt, .ease = {.bust = 0, .waist = 20, .hip = 120}});
  ASSERT_EQ(g.girths.size(), 2u);
  EXPECT_EQ(g.girths[0].level, "waist");
  EXPECT_NEAR(g.girths[0].garment, g.girths[0].body + 20, 2.0);
  EXPECT_NEAR(g.girths[1].garment, g.girths[1].body + 120, 2.0);
}

TEST(MakeGarment, dress_has_the_pieces_and_openings_of_a_sleeveless_dress) {
  const Garment& g = dress();
  std::set<std::string> names;
  for (const auto& p : g.pieces) names.insert(p.name);
  EXPECT_EQ(names,
            (std::set<std::string>{"front_centre", "front_side_left", "front_side_right",
                                   "back_centre", "back_side_left", "back_side_right", "yoke_front",
                                   "yoke_back_left", "yoke_back_right", "shoulder_left",
                                   "shoulder_right", "skirt_front", "skirt_back"}));
  // Stitched along every seam, the garment is open at the neck, the two
  // armholes and the hem only.
  EXPECT_EQ(g.stitched_boundary_loops, 4);
  const Garment skirt = make_garment(test::garment_test_body(), {.type = GarmentType::skirt});
  EXPECT_EQ(skirt.stitched_boundary_loops, 2);  // waist and hem
}

TEST(MakeGarment, patterns_are_unfolded_and_close_to_their_3d_pieces) {
  for (const auto& p : dress().pieces) {
    EXPECT_EQ(p.strain.folded, 0) << p.name;
    EXPECT_LT(p.strain.rms, 0.05) << p.name;
    EXPECT_LT(p.strain.area_change, 0.03) << p.name;
    EXPECT_EQ(p.flat.rows(), p.mesh.vertices.rows());
    EXPECT_GE(p.flat.minCoeff(), -1e-9) << p.name;  // laid out from the origin
  }
}

// The flattening figures, recomputed edge by edge from the 3D and 2D
// meshes: edge strain RMS <= 1%, max <= 3%, area change <= 1% on every piece.
void expect_flattening_limits(const Garment& g, const std::string& body) {
  for (const auto& p : g.pieces) {
    const FlattenStrain s = flatten_strain(p.mesh, p.flat);
    EXPECT_LE(s.rms, 0.01) << body << " " << p.name;
    EXPECT_LE(s.max, 0.03) << body << " " << p.name;
    EXPECT_LE(s.area_change, 0.01) << body << " " << p.name;
    EXPECT_EQ(s.folded, 0) << body << " " << p.name;
  }
}

TEST(MakeGarment, every_piece_meets_the_flattening_limits) {
  expect_flattening_limits(dress(), "woman's dress");
  const FeatureModel mtm = read_model(std::string(SARTOR_TEST_SOURCE_DIR) +
                                      "/modeling/garment/data/bust_under_armpit.model.json");
  expect_flattening_limits(make_garment(mtm, {.type = GarmentType::bodice}),
                           "made-to-measure bodice");
  // The synthetic men's chest, bust and armpit rings lie within a few
  // millimetres under the armpit: the cloth steps in above the bust row at the
  // sides, a crease the side panels' darts along the bust row open.
  expect_flattening_limits(
      make_garment(test::garment_test_body(Sex::male), {.type = GarmentType::dress}),
      "man's dress");
}

TEST(MakeGarment, princess_lines_run_from_the_waist_through_the_bust_point) {
  // The front is cut in a centre and two side panels along the bust point's
  // column, from the waist seam up to the yoke seam; the back likewise half way
  // between the centre back and the side.
  const Garment& g = dress();
  const BodyMeasurement m = measure(test::garment_test_body());
  const Vec3 bust = m.landmarks.at("bust_left");
  const GarmentPiece& centre = piece(g, "front_centre");
  const BoundarySegment* seam = nullptr;
  for (const auto& s : centre.segments)
    if (s.name == "princess_left") seam = &s;
  ASSERT_NE(seam, nullptr);
  // The seam's point nearest the bust level lies at the bust point's side
  // offset, within a grid column (12 mm) and the cloth's ease gap.
  int nearest = seam->vertices.front();
  for (int v : seam->vertices)
    if (std::abs(centre.mesh.vertices(v, 2) - bust.z()) <
        std::abs(centre.mesh.vertices(nearest, 2) - bust.z()))
      nearest = v;
  EXPECT_LT(std::abs(centre.mesh.vertices(nearest, 2) - bust.z()), 15);
  EXPECT_NEAR(centre.mesh.vertices(nearest, 1), bust.y(), 20);
  EXPECT_GT(seam->length_3d, 0.8 * (centre.mesh.vertices.col(2).maxCoeff() -
                                    centre.mesh.vertices.col(2).minCoeff()));
  std::set<std::string> sewn;
  for (const auto& s : g.seams) {
    sewn.insert(s.piece_a + "." + s.segment_a + "/" + s.piece_b + "." + s.segment_b);
    EXPECT_LT(std::abs(s.length_a - s.length_b), 1.0) << s.piece_a << "." << s.segment_a;
  }
  for (const char* s :
       {"front_centre.princess_left/front_side_left.princess",
        "front_centre.princess_right/front_side_right.princess",
        "back_centre.princess_left/back_side_left.princess",
        "back_centre.princess_right/back_side_right.princess",
        "front_side_left.side_left/back_side_left.side_left",
        "front_centre.hem/skirt_front.waist_centre", "back_side_right.hem/skirt_back.waist_right"})
    EXPECT_TRUE(sewn.count(s)) << s;
}

TEST(MakeGarment, yoke_seams_split_the_bodice_above_the_bust) {
  // The front and back end at their yoke seams, above the bust level; the yokes
  // carry the cloth from there over the upper chest and the top of the back to
  // the neckline, and are sewn to the fronts, the backs and the shoulder pieces;
  // the back yoke's halves to each other at the centre back.
  const Garment& g = dress();
  ASSERT_EQ(g.girths[0].level, "bust");
  const double bust_z = g.girths[0].z;
  for (const char* name : {"yoke_front", "yoke_back_left", "yoke_back_right"}) {
    const GarmentPiece& p = piece(g, name);
    EXPECT_GT(p.mesh.vertices.col(2).minCoeff(), bust_z + 10) << name;
    std::set<std::string> segs;
    for (const auto& s : p.segments) segs.insert(s.name);
    EXPECT_TRUE(segs.count("yoke_centre")) << name;
  }
  std::set<std::string> sewn;
  for (const auto& s : g.seams) sewn.insert(s.piece_a + "." + s.segment_a + "/" + s.piece_b);
  for (const char* s :
       {"front_centre.yoke/yoke_front", "front_side_left.yoke/yoke_front",
        "back_centre.yoke_left/yoke_back_left", "back_side_right.yoke/yoke_back_right",
        "yoke_back_left.centre_back/yoke_back_right",
        "yoke_front.shoulder_front_left/shoulder_left",
        "yoke_back_right.shoulder_back_right/shoulder_right"})
    EXPECT_TRUE(sewn.count(s)) << s;
  // Without the centre back seam the back yoke is one piece.
  GarmentOptions one{.type = GarmentType::bodice};
  one.centre_back_seam = false;
  const Garment g1 = make_garment(test::garment_test_body(), one);
  std::set<std::string> names;
  for (const auto& p : g1.pieces) names.insert(p.name);
  EXPECT_TRUE(names.count("yoke_back"));
  EXPECT_FALSE(names.count("yoke_back_left"));
  EXPECT_EQ(g1.stitched_boundary_loops, 4);  // neck, armholes, hem
  // The front reaches the bust but not the neck.
  const GarmentPiece& front = piece(g, "front_centre");
  EXPECT_GT(front.mesh.vertices.col(2).maxCoeff(), bust_z);
  EXPECT_LT(front.mesh.vertices.col(2).maxCoeff(),
            piece(g, "yoke_front").mesh.vertices.col(2).maxCoeff() - 20);
}

// How far a pattern is over the three limits (0 when it meets them).
double limit_excess(const FlattenStrain& s) {
  return std::max(0.0, s.rms / 0.01 - 1) + std::max(0.0, s.max / 0.03 - 1) +
         std::max(0.0, s.area_change / 0.01 - 1);
}

TEST(MakeGarment, automatic_darts_lower_the_strain_where_planned_darts_are_not_enough) {
  GarmentOptions o{.type = GarmentType::dress};
  o.max_auto_darts = 0;
  const Garment plain = make_garment(test::garment_test_body(), o);
  int pieces_with_automatic = 0;
  for (const auto& with : dress().pieces) {
    const GarmentPiece& without = piece(plain, with.name);
    for (const auto& d : without.darts)
      EXPECT_EQ(d.name.rfind("dart_auto_", 0), std::string::npos) << with.name;
    int automatic = 0;
    for (const auto& d : with.darts) automatic += d.name.rfind("dart_auto_", 0) == 0;
    if (automatic == 0) continue;
    ++pieces_with_automatic;
    // Each kept slit lowered the excess over the limits by 5% at least.
    EXPECT_LT(limit_excess(with.strain), 0.95 * limit_excess(without.strain)) << with.name;
  }
  EXPECT_GE(pieces_with_automatic, 2);
}

TEST(MakeGarment, darts_open_where_the_bodice_needs_them) {
  // The planned dart of a side front: along the bust row from the side seam
  // towards the bust point (the centre panels seldom need theirs: a princess
  // line through the bust point takes most of the bust's shaping).
  const GarmentPiece& side = piece(dress(), "front_side_left");
  ASSERT_GE(side.darts.size(), 1u);
  EXPECT_EQ(side.darts[0].name, "dart_side");
  for (const auto& d : side.darts) {
    EXPECT_GT(d.intake_mm, 0.0) << d.name;
    EXPECT_GT(d.length_mm, 20.0) << d.name;
  }
  // Without darts the side front would strain more.
  GarmentOptions no_darts{.type = GarmentType::bodice};
  no_darts.strain_limit = 10, no_darts.strain_rms_limit = 10,
  no_darts.area_change_limit = 10;  // never over a limit: no darts cut
  const Garment plain = make_garment(test::garment_test_body(), no_darts);
  const GarmentPiece& plain_side = piece(plain, "front_side_left");
  EXPECT_TRUE(plain_side.darts.empty());
  EXPECT_GT(plain_side.strain.rms, side.strain.rms);
}

TEST(MakeGarment, cloth_bridges_the_step_where_the_rings_crowd_under_the_armpit) {
  // bench_garment's second man (seed 3): his chest, bust and armpit rings lie
  // within 3.3 mm of height, and a cloth following them steps in by about 7 mm
  // at the sides just above the bust row. With neither the underarm dart nor
  // the cloth hung from the yoke seams his left back side panel kept a largest
  // strain of 4.2% after six automatic darts; now every piece meets the limits
  // and the back side panels need one dart at most (the underarm dart).
  const FeatureModel body =
      synthesize_body(sample_people(builtin_population(), Sex::male, 5, 3)[1]).model;
  const Garment g = make_garment(body, {.type = GarmentType::bodice});
  for (const char* name : {"back_side_left", "back_side_right"}) {
    const GarmentPiece& p = piece(g, name);
    EXPECT_LE(p.darts.size(), 1u) << name;
    for (const auto& d : p.darts) EXPECT_EQ(d.name, "dart_side") << name;
  }
  expect_flattening_limits(g, "second man's bodice (seed 3)");
}

TEST(MakeGarment, the_benchmarks_hardest_bodices_meet_the_flattening_limits) {
  // The bench's bodices (bench_garment, 5 bodies a sex) with the largest
  // strains before the cloth was hung from the yoke seams, the yoke seams
  // moved to the across row and the automatic darts allowed 12: seed 3's
  // first man (front yoke 5.9%), seed 7's first woman (back yoke half 6.1%),
  // first man (front yoke 5.7%) and third man (side fronts 4.0%, area 1.3%).
  const std::vector<std::tuple<unsigned, Sex, int>> bodies{
      {3, Sex::male, 0}, {7, Sex::female, 0}, {7, Sex::male, 0}, {7, Sex::male, 2}};
  for (const auto& [seed, sex, i] : bodies) {
    const FeatureModel body =
        synthesize_body(sample_people(builtin_population(), sex, 5, seed)[i]).model;
    expect_flattening_limits(
        make_garment(body, {.type = GarmentType::bodice}),
        fmt::format("seed {} {} {} bodice", seed, sex == Sex::male ? "man" : "woman", i));
  }
}

TEST(MakeGarment, side_panels_meet_the_limits_where_the_bust_lies_at_the_armpit) {
  // Two of bench_garment's held-out women: seed 41's first has her bust level
  // within 2 mm of her axilla, seed 31's fifth has it above. Their side fronts
  // were at 7.9% and 4.8% largest strain: the side bust dart found no line
  // along the bust row (the armhole passes just over it), the tilted rows
  // above hid a step from the cloth hung from the yoke, and rows 1-2 mm apart
  // made millimetre edges.
  const std::vector<std::tuple<unsigned, int>> bodies{{41, 0}, {31, 4}};
  for (const auto& [seed, i] : bodies) {
    const FeatureModel body =
        synthesize_body(sample_people(builtin_population(), Sex::female, 5, seed)[i]).model;
    const BodyMeasurement m = measure(body);
    ASSERT_GT(m.values["bust_height"], m.values["axilla_height"] - 10) << seed;
    const Garment g = make_garment(body, {.type = GarmentType::bodice});
    const std::string what = fmt::format("seed {} woman {} bodice", seed, i);
    expect_flattening_limits(g, what);
    for (const auto& p : g.pieces) {
      if (p.name.rfind("front_side", 0) == 0) {
        EXPECT_TRUE(std::any_of(p.darts.begin(), p.darts.end(),
                                [](const Dart& d) { return d.name == "dart_side"; }))
            << what << ": " << p.name << " has no side bust dart";
      }
    }
  }
}

TEST(MakeGarment, skirt_holds_where_the_torsos_lowest_rings_fold) {
  // Seed 71's first man (a third set of bench seeds): his torso's crotch ring
  // lies 25 mm over the next ring and 8 mm over his hip level. Rows following
  // the rings crossed the hip row: the skirt's hip girth came out 2.4 mm over
  // body + ease and its front piece had 17% largest strain.
  const FeatureModel body =
      synthesize_body(sample_people(builtin_population(), Sex::male, 5, 71)[0]).model;
  const Garment g = make_garment(body, {.type = GarmentType::skirt});
  ASSERT_EQ(g.girths.size(), 2u);
  for (const auto& c : g.girths) EXPECT_NEAR(c.garment, c.body + c.ease, 2.0) << c.level;
  expect_flattening_limits(g, "seed 71 man 0 skirt");
}

TEST(MakeGarment, a_piece_left_over_a_limit_is_built_again) {
  // bench_garment bodies whose pieces ended over a limit with the default
  // three minimax rounds, and met them built again with five or four: seed
  // 61's fifth man's back centre (RMS 1.09%, 3.6%), seed 53's fourth woman's
  // front centre (3.6%), seed 89's fourth woman's skirt back (RMS 1.11%).
  const std::vector<std::tuple<unsigned, Sex, int, GarmentType>> bodies{
      {61, Sex::male, 4, GarmentType::bodice},
      {53, Sex::female, 3, GarmentType::bodice},
      {89, Sex::female, 3, GarmentType::skirt}};
  for (const auto& [seed, sex, i, type] : bodies) {
    const FeatureModel body =
        synthesize_body(sample_people(builtin_population(), sex, 5, seed)[i]).model;
    expect_flattening_limits(make_garment(body, {.type = type}),
                             fmt::format("seed {} {} {} {}", seed,
                                         sex == Sex::male ? "man" : "woman", i, to_string(type)));
  }
}

TEST(MakeGarment, girths_hold_where_the_bust_and_waist_levels_meet) {
  // Seed 139's fifth woman (a fifth bench set): the largest girth of her bust
  // band lies at its foot, on her belly, where her waist band's smallest lies
  // too, so the two levels are one. The row there took the waist's ease and
  // the girth came out 20 mm under body + ease.
  const FeatureModel body =
      synthesize_body(sample_people(builtin_population(), Sex::female, 5, 139)[4]).model;
  const BodyMeasurement m = measure(body);
  ASSERT_NEAR(m.levels.at("bust_level"), m.levels.at("waist_level"), 1e-6);
  const Garment g = make_garment(body, {.type = GarmentType::dress});
  ASSERT_EQ(g.girths.size(), 3u);
  for (const auto& c : g.girths) EXPECT_NEAR(c.garment, c.body + c.ease, 2.0) << c.level;
}

TEST(MakeGarment, retries_built_ahead_keep_the_patterns_of_retries_in_order) {
  // Seed 89's fourth woman's skirt back needs a retry. On two threads the one
  // that finishes the front builds the back's retries ahead of need, and drops
  // those an earlier retry makes needless; one thread builds them in order
  // only. The patterns must be the same.
  const FeatureModel body =
      synthesize_body(sample_people(builtin_population(), Sex::female, 5, 89)[3]).model;
  const Garment one = make_garment(body, {.type = GarmentType::skirt, .jobs = 1});
  const Garment two = make_garment(body, {.type = GarmentType::skirt, .jobs = 2});
  ASSERT_EQ(one.pieces.size(), two.pieces.size());
  for (std::size_t i = 0; i < one.pieces.size(); ++i) {
    const GarmentPiece &a = one.pieces[i], &b = two.pieces[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.darts.size(), b.darts.size()) << a.name;
    ASSERT_EQ(a.flat.rows(), b.flat.rows()) << a.name;
    EXPECT_EQ((a.flat - b.flat).cwiseAbs().maxCoeff(), 0.0) << a.name;
  }
}

TEST(MakeGarment, bust_girth_holds_where_the_chest_lies_above_the_armpit) {
  // bench_garment's third man of seed 17: his chest height is 8.6 mm above his
  // axilla height (so on 1.4% of ANSUR II men), so the torso rings between his
  // bust level and his armpit fold back under the bust row. The cloth followed
  // them down, the garment's slice at the bust level cut those rows too, and
  // its bust girth came out 11.3 mm over body + ease.
  const FeatureModel body =
      synthesize_body(sample_people(builtin_population(), Sex::male, 5, 17)[2]).model;
  const BodyMeasurement m = measure(body);
  ASSERT_GT(m.values["bust_height"], m.values["axilla_height"]);
  const Garment g = make_garment(body, {.type = GarmentType::bodice});
  ASSERT_EQ(g.girths.size(), 2u);
  for (const auto& c : g.girths) EXPECT_NEAR(c.garment, c.body + c.ease, 2.0) << c.level;
}

// Least distance of the garment's vertices between the crotch and the bust
// level outside the convex hull of the body's slice at their height (negative:
// inside), every `step`-th vertex.
double least_clearance(const FeatureModel& body, const Garment& g, int step) {
  const BodyRings rings = evaluate_rings(body, BodyTemplate::builtin());
  double bust = 0;
  for (const auto& c : g.girths)
    if (c.level == "bust") bust = c.z;
  const double crotch = measure(body).landmarks.at("crotch").z();
  double least = 1e9;
  const auto& V = g.stitched.vertices;
  for (int v = 0; v < V.rows(); v += step) {
    const double z = V(v, 2);
    if (z < crotch || z > bust) continue;
    const Points2 hull = convex_hull(torso_slice(rings, z));
    const Vec2 q(V(v, 0), V(v, 1));
    double d = 1e9;
    for (int i = 0; i < hull.rows(); ++i) {
      const Vec2 a = hull.row(i).transpose(), b = hull.row((i + 1) % hull.rows()).transpose();
      const double t = std::clamp((q - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      d = std::min(d, (a + t * (b - a) - q).norm());
    }
    least = std::min(least, point_in_polygon(hull, q) ? -d : d);
  }
  return least;
}

TEST(MakeGarment, cloth_stays_outside_the_body_from_crotch_to_bust) {
  // The umbrella smoothing along the columns (20 steps) pulls the cloth in
  // over convex stretches (the belly, the seat); it may not reach into the
  // body. On bench_garment's seed-3 bodies the least clearance is 3.9 mm; the
  // limit is a tenth of the hip's ease gap r = R / (2 pi), 0.95 mm.
  for (Sex sex : {Sex::female, Sex::male})
    for (int i = 0; i < 5; i += 2) {
      const FeatureModel body =
          synthesize_body(sample_people(builtin_population(), sex, 5, 3)[i]).model;
      const Garment g = make_garment(body, {.type = GarmentType::dress});
      EXPECT_GE(least_clearance(body, g, 3), 0.1 * 60 / (2 * std::numbers::pi))
          << (sex == Sex::female ? "woman " : "man ") << i;
    }
}

// How many of a piece's vertices (every `step`-th) lie inside the closed mesh
// `body`, and how many were looked at.
std::pair<int, int> vertices_inside(const TriMesh& body, const GarmentPiece& p, int step) {
  int inside = 0, total = 0;
  for (int v = 0; v < p.mesh.vertices.rows(); v += step, ++total)
    inside += std::abs(winding_number(body, p.mesh.vertices.row(v).transpose())) > 0.5;
  return {inside, total};
}

TEST(MakeGarment, cloth_above_the_armpit_lies_outside_the_body) {
  // Seed 3's first woman: the top torso rings rise 36-79 mm from front to back,
  // and a gap laid in their planes put every front-yoke vertex from the across
  // level to the neckline inside her chest, and 40% of her shoulder pieces'
  // inside her shoulders and arms. Seed 43's third woman: her top rings fold at
  // the back, and a gap along the rings' own surface normals went 12 mm into
  // her back. The yokes and shoulder pieces may keep a few vertices inside,
  // where the arm meets the armhole's lowest point.
  for (const auto& [seed, i] : {std::pair(3u, 0), std::pair(43u, 2)}) {
    const FeatureModel body =
        synthesize_body(sample_people(builtin_population(), Sex::female, 5, seed)[i]).model;
    const TriMesh mesh = build_mesh(body);
    const Garment g = make_garment(body, {.type = GarmentType::bodice});
    for (const auto& p : g.pieces) {
      if (p.name.find("yoke") == std::string::npos && p.name.find("shoulder") == std::string::npos)
        continue;
      const auto [inside, total] = vertices_inside(mesh, p, 2);
      ASSERT_GT(total, 50) << p.name;
      EXPECT_LE(inside, 0.02 * total) << "seed " << seed << " woman " << i << " " << p.name << ": "
                                      << inside << " of " << total << " inside";
    }
  }
}

TEST(MakeGarment, sewn_seams_are_equal_on_the_patterns_within_1_mm) {
  const Garment& g = dress();
  EXPECT_GE(g.seams.size(), 10u);
  for (const auto& s : g.seams) {
    // Both sides come from the same points on the cloth surface, and the
    // flattening keeps every seam's 3D length, so they are equal by construction.
    const double mean = 0.5 * (s.length_a + s.length_b);
    EXPECT_GT(mean, 20) << s.piece_a << "." << s.segment_a;
    EXPECT_LT(std::abs(s.length_a - s.length_b), 1.0) << s.piece_a << "." << s.segment_a;
  }
  // And each side is its 3D length.
  for (const auto& p : g.pieces)
    for (const auto& seg : p.segments)
      if (seg.vertices.size() >= 2) {
        EXPECT_NEAR(seg.length_2d, seg.length_3d, 0.01) << p.name << "." << seg.name;
      }
}

TEST(MakeGarment, armhole_stays_above_the_bust_row) {
  // A made-to-measure body (sartor generate from a surrogate trained on 57
  // scanned bodies; bust 880, waist 700, hip 960, stature 1600) whose bust row
  // lies 9 mm under the armpit: an armhole cut the default 20 mm under the
  // armpit took the garment's sides away at the bust level, and the bust girth
  // came out 10.5 mm short of body + ease.
  const FeatureModel body = read_model(std::string(SARTOR_TEST_SOURCE_DIR) +
                                       "/modeling/garment/data/bust_under_armpit.model.json");
  const Garment g = make_garment(body, {.type = GarmentType::dress});
  ASSERT_EQ(g.girths.size(), 3u);
  for (const auto& c : g.girths) EXPECT_NEAR(c.garment, c.body + c.ease, 2.0) << c.level;
}

TEST(MakeGarment, cut_line_lies_outside_the_sew_line_by_the_seam_allowance) {
  const Garment g = make_garment(test::garment_test_body(),
                                 {.type = GarmentType::skirt, .seam_allowance_mm = 15});
  for (const auto& p : g.pieces) {
    ASSERT_GT(p.cut_line.rows(), 3);
    // Areas: the cut polygon is larger by about perimeter x allowance.
    auto area = [](const Points2& q) {
      double a = 0;
      for (int i = 0; i < q.rows(); ++i) {
        const int j = (i + 1) % q.rows();
        a += q(i, 0) * q(j, 1) - q(j, 0) * q(i, 1);
      }
      return 0.5 * a;
    };
    Points2 sew(p.boundary.size(), 2);
    for (std::size_t i = 0; i < p.boundary.size(); ++i) sew.row(i) = p.flat.row(p.boundary[i]);
    double perimeter = 0;
    for (int i = 0; i < p.cut_line.rows(); ++i)
      perimeter += (p.cut_line.row((i + 1) % p.cut_line.rows()) - p.cut_line.row(i)).norm();
    const double grow = area(p.cut_line) - area(sew);
    EXPECT_GT(grow, 0.8 * 15 * (perimeter - 2 * M_PI * 15)) << p.name;
    EXPECT_FALSE(p.notches.empty()) << p.name;
  }
}

TEST(MakeGarment, rejects_bad_options) {
  const FeatureModel& body = test::garment_test_body();
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [&] { make_garment(body, {.ease = {.bust = -5}}); }, {"ease.bust"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [&] { make_garment(body, {.grid_spacing_mm = 1}); }, {"grid_spacing"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [&] { make_garment(body, {.yoke_back_level = 1.5}); }, {"yoke_back_level"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [&] { make_garment(body, {.type = GarmentType::skirt, .skirt_length_mm = 50}); },
      {"skirt length", "above the hip"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { parse_garment_type("coat"); }, {"coat"}));
}

}  // namespace
}  // namespace sartor::modeling
