#include "modeling/garment/write_garment.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <system_error>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"

namespace sartor::modeling {

namespace {

constexpr double kGap = 40;  // mm between pieces in a layout

struct Box {
  Vec2 lo{1e300, 1e300}, hi{-1e300, -1e300};
  void add(const Vec2& p) { lo = lo.cwiseMin(p), hi = hi.cwiseMax(p); }
};

Box piece_box(const GarmentPiece& p) {
  Box b;
  for (int i = 0; i < p.cut_line.rows(); ++i) b.add(p.cut_line.row(i).transpose());
  for (int v : p.boundary) b.add(p.flat.row(v).transpose());
  return b;
}

std::vector<Vec2> sew_points(const GarmentPiece& p) {
  std::vector<Vec2> out;
  for (int v : p.boundary) out.push_back(p.flat.row(v).transpose());
  return out;
}

std::vector<Vec2> cut_points(const GarmentPiece& p) {
  std::vector<Vec2> out;
  for (int i = 0; i < p.cut_line.rows(); ++i) out.push_back(p.cut_line.row(i).transpose());
  return out;
}

// Pieces side by side: the offset that moves each piece's box to its place.
std::vector<Vec2> layout(const Garment& g, Box* total) {
  std::vector<Vec2> offs;
  double x = 0;
  Box all;
  for (const auto& p : g.pieces) {
    const Box b = piece_box(p);
    const Vec2 off(x - b.lo.x(), -b.lo.y());
    offs.push_back(off);
    all.add(b.lo + off), all.add(b.hi + off);
    x += (b.hi.x() - b.lo.x()) + kGap;
  }
  if (total) *total = all;
  return offs;
}

std::string f3(double v) { return fmt::format("{:.3f}", v); }

// ---- SVG ----------------------------------------------------------------------

// The SVG elements of a piece, y flipped (SVG's y runs down), moved by `off`
// then placed so that pattern y = top maps to SVG y = margin.
std::string svg_piece_elements(const GarmentPiece& p, const Vec2& off, double top, double margin) {
  auto X = [&](const Vec2& q) { return q.x() + off.x() + margin; };
  auto Y = [&](const Vec2& q) { return top - (q.y() + off.y()) + margin; };
  auto poly = [&](const std::vector<Vec2>& pts, const char* style) {
    std::string s = "<polygon points=\"";
    for (const auto& q : pts) s += f3(X(q)) + "," + f3(Y(q)) + " ";
    s += fmt::format("\" {}/>\n", style);
    return s;
  };
  std::string s = fmt::format("<g id=\"{}\">\n", p.name);
  s += poly(cut_points(p), "class=\"cut\" fill=\"none\" stroke=\"#000\" stroke-width=\"0.5\"");
  s += poly(
      sew_points(p),
      "class=\"sew\" fill=\"none\" stroke=\"#555\" stroke-width=\"0.35\" stroke-dasharray=\"4 2\"");
  for (const auto& n : p.notches)
    s += fmt::format(
        "<line class=\"notch\" x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#000\" "
        "stroke-width=\"0.5\"/>\n",
        f3(X(n[0])), f3(Y(n[0])), f3(X(n[1])), f3(Y(n[1])));
  const Vec2 a = p.grain[0], b = p.grain[1];
  s += fmt::format(
      "<line class=\"grain\" x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#000\" "
      "stroke-width=\"0.5\"/>\n",
      f3(X(a)), f3(Y(a)), f3(X(b)), f3(Y(b)));
  for (const auto& [tip, dir] : {std::pair{b, Vec2(0, -1)}, std::pair{a, Vec2(0, 1)}}) {
    const Vec2 l = tip + 8 * dir + Vec2(-3, 0), r = tip + 8 * dir + Vec2(3, 0);
    s += fmt::format(
        "<polyline class=\"grain\" points=\"{},{} {},{} {},{}\" fill=\"none\" stroke=\"#000\" "
        "stroke-width=\"0.5\"/>\n",
        f3(X(l)), f3(Y(l)), f3(X(tip)), f3(Y(tip)), f3(X(r)), f3(Y(r)));
  }
  const Vec2 c = 0.5 * (a + b) + Vec2(6, 0);
  s += fmt::format(
      "<text class=\"name\" x=\"{}\" y=\"{}\" font-family=\"sans-serif\" "
      "font-size=\"10\">{}</text>\n",
      f3(X(c)), f3(Y(c)), p.name);
  s += fmt::format(
      "<text x=\"{}\" y=\"{}\" font-family=\"sans-serif\" font-size=\"6\">cut 1, seam allowance "
      "included</text>\n",
      f3(X(c)), f3(Y(c) + 9));
  s += "</g>\n";
  return s;
}

std::string svg_document(double w, double h, const std::string& body) {
  return fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}mm\" height=\"{1}mm\" viewBox=\"0 0 "
      "{0} {1}\">\n{2}</svg>\n",
      f3(w), f3(h), body);
}

// ---- DXF (R12) ----------------------------------------------------------------

void pair(std::string& s, int code, const std::string& value) {
  s += fmt::format("{}\n{}\n", code, value);
}
void pair(std::string& s, int code, double value) { s += fmt::format("{}\n{:.4f}\n", code, value); }
void pair(std::string& s, int code, int value) { s += fmt::format("{}\n{}\n", code, value); }

void dxf_polyline(std::string& s, const std::vector<Vec2>& pts, const std::string& layer) {
  pair(s, 0, "POLYLINE"), pair(s, 8, layer), pair(s, 66, 1);
  pair(s, 10, 0.0), pair(s, 20, 0.0), pair(s, 30, 0.0), pair(s, 70, 1);
  for (const auto& q : pts) {
    pair(s, 0, "VERTEX"), pair(s, 8, layer);
    pair(s, 10, q.x()), pair(s, 20, q.y()), pair(s, 30, 0.0);
  }
  pair(s, 0, "SEQEND"), pair(s, 8, layer);
}
void dxf_line(std::string& s, const Vec2& a, const Vec2& b, const std::string& layer) {
  pair(s, 0, "LINE"), pair(s, 8, layer);
  pair(s, 10, a.x()), pair(s, 20, a.y()), pair(s, 30, 0.0);
  pair(s, 11, b.x()), pair(s, 21, b.y()), pair(s, 31, 0.0);
}
void dxf_text(std::string& s, const Vec2& at, double height, const std::string& text,
              const std::string& layer) {
  pair(s, 0, "TEXT"), pair(s, 8, layer);
  pair(s, 10, at.x()), pair(s, 20, at.y()), pair(s, 30, 0.0), pair(s, 40, height), pair(s, 1, text);
}

}  // namespace

double sew_line_length(const GarmentPiece& p) {
  const auto pts = sew_points(p);
  double L = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) L += (pts[(i + 1) % pts.size()] - pts[i]).norm();
  return L;
}

std::string piece_svg(const GarmentPiece& p) {
  const Box b = piece_box(p);
  const double m = 10;
  return svg_document(b.hi.x() - b.lo.x() + 2 * m, b.hi.y() - b.lo.y() + 2 * m,
                      svg_piece_elements(p, -b.lo, b.hi.y() - b.lo.y(), m));
}

std::string garment_preview_svg(const Garment& g) {
  Box total;
  const auto offs = layout(g, &total);
  const double m = 20;
  std::string body = "<rect width=\"100%\" height=\"100%\" fill=\"#fff\"/>\n";
  for (std::size_t i = 0; i < g.pieces.size(); ++i)
    body += svg_piece_elements(g.pieces[i], offs[i], total.hi.y(), m);
  body += fmt::format(
      "<text x=\"{}\" y=\"{}\" font-family=\"sans-serif\" font-size=\"12\">sartor {} pattern, "
      "mm</text>\n",
      m, total.hi.y() + 2 * m, to_string(g.type));
  return svg_document(total.hi.x() - total.lo.x() + 2 * m, total.hi.y() - total.lo.y() + 3 * m,
                      body);
}

std::string garment_dxf(const Garment& g) {
  std::string s;
  pair(s, 0, "SECTION"), pair(s, 2, "HEADER");
  pair(s, 9, "$ACADVER"), pair(s, 1, "AC1009");
  pair(s, 9, "$MEASUREMENT"), pair(s, 70, 1);  // metric
  pair(s, 0, "ENDSEC");
  pair(s, 0, "SECTION"), pair(s, 2, "TABLES");
  pair(s, 0, "TABLE"), pair(s, 2, "LTYPE"), pair(s, 70, 1);
  pair(s, 0, "LTYPE"), pair(s, 2, "CONTINUOUS"), pair(s, 70, 0), pair(s, 3, "Solid line");
  pair(s, 72, 65), pair(s, 73, 0), pair(s, 40, 0.0);
  pair(s, 0, "ENDTAB");
  const std::vector<std::pair<std::string, int>> layers{
      {"0", 7}, {"1", 7}, {"4", 1}, {"7", 3}, {"14", 5}};
  pair(s, 0, "TABLE"), pair(s, 2, "LAYER"), pair(s, 70, int(layers.size()));
  for (const auto& [name, colour] : layers) {
    pair(s, 0, "LAYER"), pair(s, 2, name), pair(s, 70, 0), pair(s, 62, colour),
        pair(s, 6, "CONTINUOUS");
  }
  pair(s, 0, "ENDTAB");
  pair(s, 0, "ENDSEC");
  pair(s, 0, "SECTION"), pair(s, 2, "BLOCKS");
  for (const auto& p : g.pieces) {
    pair(s, 0, "BLOCK"), pair(s, 8, "0"), pair(s, 2, p.name), pair(s, 70, 0);
    pair(s, 10, 0.0), pair(s, 20, 0.0), pair(s, 30, 0.0), pair(s, 3, p.name);
    dxf_polyline(s, cut_points(p), "1");
    const Vec2 c = 0.5 * (p.grain[0] + p.grain[1]) + Vec2(6, 0);
    dxf_text(s, c, 8, "Piece Name: " + p.name, "1");
    dxf_text(s, c - Vec2(0, 12), 6, "Quantity: 1", "1");
    for (const auto& n : p.notches) dxf_line(s, n[0], n[1], "4");
    dxf_line(s, p.grain[0], p.grain[1], "7");
    dxf_polyline(s, sew_points(p), "14");
    pair(s, 0, "ENDBLK"), pair(s, 8, "0");
  }
  pair(s, 0, "ENDSEC");
  pair(s, 0, "SECTION"), pair(s, 2, "ENTITIES");
  const auto offs = layout(g, nullptr);
  for (std::size_t i = 0; i < g.pieces.size(); ++i) {
    pair(s, 0, "INSERT"), pair(s, 8, "0"), pair(s, 2, g.pieces[i].name);
    pair(s, 10, offs[i].x()), pair(s, 20, offs[i].y()), pair(s, 30, 0.0);
  }
  pair(s, 0, "ENDSEC");
  pair(s, 0, "EOF");
  return s;
}

nlohmann::json garment_summary(const Garment& g) {
  nlohmann::json j;
  j["type"] = to_string(g.type);
  j["seconds"] = g.seconds;
  j["units"] = "mm";
  auto& pieces = j["pieces"] = nlohmann::json::array();
  for (const auto& p : g.pieces) {
    nlohmann::json q;
    q["name"] = p.name;
    q["vertices"] = p.mesh.vertices.rows();
    q["triangles"] = p.mesh.faces.rows();
    q["strain"] = {{"rms", p.strain.rms},
                   {"max", p.strain.max},
                   {"area_change", p.strain.area_change},
                   {"folded_triangles", p.strain.folded}};
    q["sew_line_length"] = sew_line_length(p);
    q["notches"] = p.notches.size();
    auto& darts = q["darts"] = nlohmann::json::array();
    for (const auto& d : p.darts)
      darts.push_back({{"name", d.name}, {"intake", d.intake_mm}, {"length", d.length_mm}});
    auto& segs = q["segments"] = nlohmann::json::array();
    for (const auto& s : p.segments)
      segs.push_back({{"name", s.name}, {"length_3d", s.length_3d}, {"length_2d", s.length_2d}});
    pieces.push_back(q);
  }
  auto& seams = j["seams"] = nlohmann::json::array();
  for (const auto& s : g.seams)
    seams.push_back({{"a", s.piece_a + "." + s.segment_a},
                     {"b", s.piece_b + "." + s.segment_b},
                     {"length_a", s.length_a},
                     {"length_b", s.length_b}});
  auto& girths = j["girths"] = nlohmann::json::array();
  for (const auto& c : g.girths)
    girths.push_back({{"level", c.level},
                      {"z", c.z},
                      {"body", c.body},
                      {"ease", c.ease},
                      {"garment", c.garment}});
  j["stitched"] = {{"vertices", g.stitched.vertices.rows()},
                   {"triangles", g.stitched.faces.rows()},
                   {"boundary_loops", g.stitched_boundary_loops}};
  return j;
}

std::vector<std::filesystem::path> write_garment(const Garment& g,
                                                 const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw IoError(dir.string() + ": cannot create the output folder" +
                  (ec ? " (" + ec.message() + ")" : ""));
  // Everything in memory first, so a failure while making a file writes nothing.
  std::vector<std::pair<fs::path, std::string>> files;
  for (const auto& p : g.pieces) files.emplace_back(dir / (p.name + ".svg"), piece_svg(p));
  files.emplace_back(dir / "preview.svg", garment_preview_svg(g));
  files.emplace_back(dir / "pattern.dxf", garment_dxf(g));
  files.emplace_back(dir / "garment.json", garment_summary(g).dump(1) + "\n");
  std::vector<fs::path> written;
  write_mesh(dir / "garment.glb", g.stitched);
  written.push_back(dir / "garment.glb");
  write_mesh(dir / "garment.obj", g.stitched);
  written.push_back(dir / "garment.obj");
  for (const auto& [path, text] : files) {
    detail::write_file_atomically(path, text);
    written.push_back(path);
  }
  return written;
}

}  // namespace sartor::modeling
