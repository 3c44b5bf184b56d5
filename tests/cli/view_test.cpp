// The WebGL viewer page (modeling/io/html_view.h) and `sartor view`: what the page
// embeds, what it refuses, and, when Debian's chromium is installed, that a real
// browser draws the meshes without a console error.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "modeling/core/errors.h"
#include "modeling/io/html_view.h"
#include "modeling/io/mesh_io.h"
#include "tests/helpers.h"

namespace sartor {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace sartor::modeling;

using test::quote;

std::string decode_base64(const std::string& s) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::string out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    const int v = value(c);
    if (v < 0) continue;  // '=' padding
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xff));
    }
  }
  return out;
}

// The embedded data document of the viewer with element id `id`.
json embedded_data(const std::string& page, const std::string& id = "sartor-view") {
  const std::string open = "id=\"" + id + "-data\">";
  const std::size_t a = page.find(open);
  if (a == std::string::npos) return nullptr;
  const std::size_t b = page.find("</script>", a);
  return json::parse(page.substr(a + open.size(), b - a - open.size()));
}

TEST(HtmlView, page_embeds_float_positions_and_indices_and_fetches_nothing) {
  const TriMesh box = test::box({0, 0, 0}, {300, 200, 1700});
  const std::string page = html_view_page({{"box", box}});
  EXPECT_NE(page.find("<!DOCTYPE html>"), std::string::npos);
  EXPECT_NE(page.find("default-src 'none'"), std::string::npos) << "no offline policy";
  for (const char* fetch : {"http://", "https://", " src=", "<link", "import("})
    EXPECT_EQ(page.find(fetch), std::string::npos) << fetch;
  const json data = embedded_data(page);
  ASSERT_TRUE(data.is_object());
  ASSERT_EQ(data["meshes"].size(), 1u);
  const json& m = data["meshes"][0];
  EXPECT_EQ(m["encoding"], "f32");
  EXPECT_EQ(m["vertices"], 8);
  EXPECT_EQ(m["triangles"], 12);
  const std::string pos = decode_base64(m["positions"]);
  const std::string idx = decode_base64(m["indices"]);
  ASSERT_EQ(pos.size(), 8u * 3 * 4);
  EXPECT_EQ(m["index_encoding"], "u16");
  ASSERT_EQ(idx.size(), 12u * 3 * 2);
  for (int v = 0; v < 8; ++v)
    for (int a = 0; a < 3; ++a) {
      float f;
      std::memcpy(&f, pos.data() + 4 * (3 * v + a), 4);
      EXPECT_EQ(f, static_cast<float>(box.vertices(v, a)));
    }
  for (int t = 0; t < 12; ++t)
    for (int c = 0; c < 3; ++c) {
      std::uint16_t u;
      std::memcpy(&u, idx.data() + 2 * (3 * t + c), 2);
      EXPECT_EQ(u, static_cast<std::uint16_t>(box.faces(t, c)));
    }
}

TEST(HtmlView, large_meshes_are_quantised_to_16_bits_within_half_a_step) {
  const TriMesh ball = test::icosphere(250, 3, {0, 0, 900});
  const std::string page = html_view_page({{"ball", ball}}, {.quantise_above_vertices = 100});
  const json m = embedded_data(page)["meshes"][0];
  ASSERT_EQ(m["encoding"], "u16");
  const std::string pos = decode_base64(m["positions"]);
  ASSERT_EQ(pos.size(), static_cast<std::size_t>(ball.vertices.rows()) * 3 * 2);
  double worst = 0;
  for (Eigen::Index v = 0; v < ball.vertices.rows(); ++v)
    for (int a = 0; a < 3; ++a) {
      std::uint16_t q;
      std::memcpy(&q, pos.data() + 2 * (3 * v + a), 2);
      const double lo = m["lo"][a], hi = m["hi"][a];
      const double back = lo + (hi - lo) * q / 65535.0;
      worst = std::max(worst, std::abs(back - ball.vertices(v, a)));
    }
  EXPECT_LE(worst, 500.0 / 65535 / 2 + 1e-9);
  EXPECT_GT(worst, 0.0) << "positions came back exact: not quantised";
}

TEST(HtmlView, meshes_over_65536_vertices_get_32_bit_indices) {
  TriMesh big;
  big.vertices.setZero(70000, 3);
  big.vertices.col(0).setLinSpaced(0, 1000);
  big.faces.resize(2, 3);
  big.faces << 0, 1, 69999, 69998, 2, 3;
  const json m = embedded_data(html_view_page({{"big", big}}))["meshes"][0];
  EXPECT_EQ(m["index_encoding"], "u32");
  const std::string idx = decode_base64(m["indices"]);
  ASSERT_EQ(idx.size(), 2u * 3 * 4);
  std::uint32_t u;
  std::memcpy(&u, idx.data() + 8, 4);
  EXPECT_EQ(u, 69999u);
}

TEST(HtmlView, names_are_escaped_in_the_legend_and_the_data) {
  const std::string page =
      html_view_page({{"</script><b>x</b>", test::box({0, 0, 0}, {1, 1, 1})}}, {.title = "a<b"});
  EXPECT_EQ(page.find("</script><b>"), std::string::npos);
  EXPECT_EQ(page.find("<title>a<b"), std::string::npos);
  EXPECT_NE(page.find("&lt;/script&gt;"), std::string::npos);
  EXPECT_EQ(embedded_data(page)["meshes"][0]["name"], "</script><b>x</b>");
}

TEST(HtmlView, refuses_meshes_it_cannot_show) {
  TriMesh empty;
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { html_view_page({{"e", empty}}); },
                                                   {"e:", "nothing to show"}));
  TriMesh nan = test::box({0, 0, 0}, {1, 1, 1});
  nan.vertices(3, 1) = std::nan("");
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { html_view_page({{"n", nan}}); },
                                                   {"n:", "vertex 3"}));
  TriMesh bad = test::box({0, 0, 0}, {1, 1, 1});
  bad.faces(0, 2) = 8;
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { html_view_page({{"b", bad}}); },
                                                   {"b:", "outside its 8 vertices"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>([&] { html_view_page({}); }, {"no meshes"}));
  EXPECT_TRUE(test::throws_with<InvalidInputError>(
      [&] { html_view_fragment({{"b", test::box({0, 0, 0}, {1, 1, 1})}}, "a b\""); },
      {"element id"}));
}

TEST(HtmlView, fragments_share_one_script_in_a_page) {
  const std::vector<ViewMesh> one{{"box", test::box({0, 0, 0}, {1, 1, 1})}};
  const std::string a = html_view_fragment(one, "first"), b = html_view_fragment(one, "second");
  EXPECT_EQ(a.find("function perspective"), std::string::npos) << "the script belongs once per page";
  EXPECT_NE(html_viewer_script().find("window.sartorViewer"), std::string::npos);
  EXPECT_TRUE(embedded_data(a, "first").is_object());
  EXPECT_TRUE(embedded_data(b, "second").is_object());
}

TEST(HtmlView, meshes_of_one_slot_share_a_place_and_the_others_get_their_own) {
  const TriMesh body = test::cylinder(150, 1700, 24, 6, true);
  const TriMesh dress = test::cylinder(190, 900, 24, 4, false);
  const json data = embedded_data(html_view_page({{"body", body, -1, 0}, {"body", body, 0, 0}, {"dress", dress, 0}}));
  ASSERT_EQ(data["meshes"].size(), 3u);
  EXPECT_EQ(data["meshes"][0]["slot"], -1);
  EXPECT_EQ(data["meshes"][1]["slot"], 0);
  EXPECT_EQ(data["meshes"][2]["slot"], 0);
  EXPECT_EQ(data["meshes"][0]["colour"], data["meshes"][1]["colour"]) << "an explicit colour";
  EXPECT_NE(data["meshes"][2]["colour"], data["meshes"][0]["colour"]) << "the list position's colour";
  // The default keeps every mesh in a place of its own.
  EXPECT_EQ(embedded_data(html_view_page({{"a", body}, {"b", dress}}))["meshes"][1]["slot"], -1);
}

// ---- the command --------------------------------------------------------------

using test::RunResult;
using test::sartor;

TEST(ViewCommand, writes_one_page_for_several_meshes_and_summarises_with_json) {
  const fs::path dir = test::scratch_dir();
  write_mesh(dir / "a.ply", test::box({0, 0, 0}, {300, 200, 1700}));
  write_mesh(dir / "b.obj", test::icosphere(300, 2, {0, 0, 800}));
  write_mesh(dir / "c.glb", test::cylinder(150, 1500, 24, 6, true));
  const RunResult r = sartor("view " + quote(dir / "a.ply") + " " + quote(dir / "b.obj") + " " +
                             quote(dir / "c.glb") + " -o " + quote(dir / "v.html") + " --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json doc = json::parse(r.out);
  ASSERT_EQ(doc["meshes"].size(), 3u);
  EXPECT_EQ(doc["meshes"][0]["vertices"], 8);
  EXPECT_EQ(doc["meshes"][1]["triangles"], 320);
  const std::string page = test::slurp(dir / "v.html");
  EXPECT_EQ(doc["bytes"], page.size());
  EXPECT_EQ(embedded_data(page)["meshes"].size(), 3u);
}

TEST(ViewCommand, a_bad_mesh_fails_with_its_name_and_writes_nothing) {
  const fs::path dir = test::scratch_dir();
  write_mesh(dir / "good.ply", test::box({0, 0, 0}, {1, 1, 1}));
  test::write_file(dir / "broken.stl", "solid x\n  facet normal 0 0 1\n    outer loop\n");
  const RunResult r = sartor("view " + quote(dir / "good.ply") + " " + quote(dir / "broken.stl") +
                             " -o " + quote(dir / "v.html"));
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find((dir / "broken.stl").string()), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "v.html"));
  const RunResult missing = sartor("view " + quote(dir / "nope.glb") + " -o " + quote(dir / "v.html"));
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.err.find("nope.glb: no such file"), std::string::npos) << missing.err;
  EXPECT_FALSE(fs::exists(dir / "v.html"));
}

// ---- in a real browser -----------------------------------------------------------

using test::chromium_command;
using test::console_lines;
using test::find_chromium;

TEST(ViewInBrowser, chromium_draws_a_body_and_a_box_side_by_side_without_console_errors) {
  const std::string chromium = find_chromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (scripts/test.sh installs it)";
  if (test::run("command -v python3") != 0) GTEST_SKIP() << "python3 is not installed";
  const fs::path dir = test::scratch_dir();
  // A synthesised body (warm colour, on the left) and a box (cool, on the right).
  RunResult r = sartor("synth --count 1 --seed 5 --sex female --no-scan --json --out " +
                       quote(dir / "bodies"));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string id = json::parse(r.out)["bodies"][0]["id"];
  r = sartor("export " + quote(dir / "bodies" / (id + ".model.json")) + " -o " +
             quote(dir / "body.glb"));
  ASSERT_EQ(r.code, 0) << r.err;
  write_mesh(dir / "box.stl", test::box({-150, -150, 0}, {150, 150, 1600}));
  r = sartor("view " + quote(dir / "body.glb") + " " + quote(dir / "box.stl") + " -o " +
             quote(dir / "view.html"));
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string url = "file://" + fs::absolute(dir / "view.html").string();

  std::string dom, log;
  const int dumped = test::run(chromium_command(chromium, dir / "profile1") + " --dump-dom " +
                                   quote(url), &dom, &log);
  ASSERT_EQ(dumped, 0) << log;
  EXPECT_NE(dom.find("data-status=\"ok\""), std::string::npos)
      << "the viewer did not draw";
  const std::size_t errors = dom.find("<pre id=\"sartor-errors\"");
  EXPECT_EQ(errors, std::string::npos) << dom.substr(errors == std::string::npos ? 0 : errors, 500);
  EXPECT_EQ(dom.find("<title>error"), std::string::npos);
  const auto console = console_lines(log);
  EXPECT_TRUE(console.empty()) << console.front();

  const fs::path shot = dir / "shot.png";
  const int shot_rc = test::run(chromium_command(chromium, dir / "profile2") + " --screenshot=" +
                                    quote(shot) + " " + quote(url), nullptr, &log);
  ASSERT_EQ(shot_rc, 0) << log;
  ASSERT_TRUE(fs::exists(shot)) << log;
  std::string stats_text;
  ASSERT_EQ(test::run("python3 " + quote(fs::path(SARTOR_TEST_SOURCE_DIR) / "cli/png_regions.py") +
                          " " + quote(shot) + " 244,244,244", &stats_text), 0);
  const json stats = json::parse(stats_text);
  ASSERT_FALSE(stats["canvas"].is_null()) << "no canvas background in the screenshot";
  const json& left = stats["left"];
  const json& right = stats["right"];
  // The body covers a few percent of its half, the box more; both are shaded in
  // their own colours (skin is warm, the second palette colour is blue).
  EXPECT_GT(left["drawn"].get<double>(), 0.02 * left["total"].get<double>()) << stats_text;
  EXPECT_GT(right["drawn"].get<double>(), 0.02 * right["total"].get<double>()) << stats_text;
  EXPECT_GT(left["warm"].get<double>(), 0.9 * left["drawn"].get<double>()) << stats_text;
  EXPECT_GT(right["cool"].get<double>(), 0.9 * right["drawn"].get<double>()) << stats_text;
  // Nothing is drawn over most of the canvas: the meshes are framed, not smeared.
  EXPECT_LT(left["drawn"].get<double>(), 0.6 * left["total"].get<double>()) << stats_text;
}

}  // namespace
}  // namespace sartor
