#include "modeling/garment/write_garment.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "tests/helpers.h"
#include "tests/modeling/garment/garment_fixture.h"

namespace sartor::modeling {
namespace {

namespace fs = std::filesystem;

const Garment& bodice() {
  static const Garment g = make_garment(test::garment_test_body(), {.type = GarmentType::bodice});
  return g;
}

// Reads a DXF with Debian's python3-ezdxf and prints, per block: the closed
// polylines per layer with their lengths, and the LINE count per layer.
constexpr const char* kReadDxf = R"(import json, sys, math
import ezdxf
doc = ezdxf.readfile(sys.argv[1])
out = {"inserts": [i.dxf.name for i in doc.modelspace().query("INSERT")], "blocks": {}}
for b in doc.blocks:
    if b.name.startswith("*"):
        continue
    info = {"polylines": {}, "lines": {}, "texts": []}
    for e in b:
        layer = e.dxf.layer
        if e.dxftype() == "POLYLINE":
            pts = [(v.dxf.location.x, v.dxf.location.y) for v in e.vertices]
            n = len(pts)
            length = sum(math.dist(pts[i], pts[(i + 1) % n]) for i in range(n))
            info["polylines"].setdefault(layer, []).append({"closed": e.is_closed, "length": length})
        elif e.dxftype() == "LINE":
            info["lines"][layer] = info["lines"].get(layer, 0) + 1
        elif e.dxftype() == "TEXT":
            info["texts"].append([layer, e.dxf.text])
    out["blocks"][b.name] = info
print(json.dumps(out))
)";

TEST(WriteGarment, dxf_reads_back_with_ezdxf_in_the_aama_layers) {
  if (test::run("/usr/bin/python3 -c 'import ezdxf' 2>/dev/null") != 0)
    GTEST_SKIP() << "python3-ezdxf is not installed";
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "read_dxf.py", kReadDxf);
  test::write_file(dir / "pattern.dxf", garment_dxf(bodice()));
  std::string out;
  ASSERT_EQ(test::run("/usr/bin/python3 '" + (dir / "read_dxf.py").string() + "' '" +
                          (dir / "pattern.dxf").string() + "'",
                      &out),
            0);
  const auto doc = nlohmann::json::parse(out);
  ASSERT_EQ(doc["blocks"].size(), bodice().pieces.size());
  ASSERT_EQ(doc["inserts"].size(), bodice().pieces.size());
  for (const auto& p : bodice().pieces) {
    ASSERT_TRUE(doc["blocks"].contains(p.name)) << p.name;
    const auto& b = doc["blocks"][p.name];
    // Layer 14: the sew line, closed, as long as the pattern's.
    ASSERT_EQ(b["polylines"]["14"].size(), 1u) << p.name;
    EXPECT_TRUE(b["polylines"]["14"][0]["closed"].get<bool>());
    EXPECT_NEAR(b["polylines"]["14"][0]["length"].get<double>(), sew_line_length(p), 0.01)
        << p.name;
    // Layer 1: the cut line, closed, longer than the sew line of a convex-ish piece
    // less its darts; and the piece name.
    ASSERT_EQ(b["polylines"]["1"].size(), 1u) << p.name;
    EXPECT_TRUE(b["polylines"]["1"][0]["closed"].get<bool>());
    bool named = false;
    for (const auto& t : b["texts"])
      named = named || (t[0] == "1" && t[1] == "Piece Name: " + p.name);
    EXPECT_TRUE(named) << p.name;
    EXPECT_EQ(b["lines"].value("4", 0), int(p.notches.size())) << p.name;
    EXPECT_EQ(b["lines"].value("7", 0), 1) << p.name;
  }
}

TEST(WriteGarment, writes_every_file_and_the_meshes_read_back) {
  const fs::path dir = test::scratch_dir() / "out";
  const auto files = write_garment(bodice(), dir);
  EXPECT_EQ(files.size(), bodice().pieces.size() + 5);
  for (const auto& f : files) EXPECT_GT(fs::file_size(f), 100u) << f;
  const TriMesh obj = read_mesh(dir / "garment.obj");
  EXPECT_EQ(obj.faces.rows(), bodice().stitched.faces.rows());
  const TriMesh glb = read_mesh(dir / "garment.glb");
  EXPECT_EQ(glb.faces.rows(), bodice().stitched.faces.rows());
  const std::string svg = test::slurp(dir / "front_centre.svg");
  EXPECT_NE(svg.find("mm\" height="), std::string::npos);
  for (const char* cls :
       {"class=\"cut\"", "class=\"sew\"", "class=\"grain\"", "class=\"notch\"", ">front_centre<"})
    EXPECT_NE(svg.find(cls), std::string::npos) << cls;
  const auto summary = nlohmann::json::parse(test::slurp(dir / "garment.json"));
  EXPECT_EQ(summary["pieces"].size(), bodice().pieces.size());
  EXPECT_EQ(summary["type"], "bodice");
}

TEST(WriteGarment, an_unwritable_folder_is_an_io_error) {
  const fs::path dir = test::scratch_dir();
  test::write_file(dir / "file", "x");
  EXPECT_TRUE(
      test::throws_with<IoError>([&] { write_garment(bodice(), dir / "file" / "sub"); }, {"file"}));
}

}  // namespace
}  // namespace sartor::modeling
