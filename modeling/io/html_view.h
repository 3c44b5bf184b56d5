#pragma once
/// \file A self-contained WebGL viewer for triangle meshes, as HTML: the meshes are
/// embedded in the page (base64 of little-endian float32 positions and uint16
/// indices, uint32 above 65,536 vertices), so it works offline and fetches nothing.
///
///     std::vector<ViewMesh> meshes{{"body", read_mesh("body.glb")},
///                                  {"dress", read_mesh("dress.obj")}};
///     detail::write_file_atomically("view.html", html_view_page(meshes));
///
/// The viewer places the meshes side by side (the first on the left, along +y,
/// which is screen right seen from the front, +x; meshes sharing a ViewMesh::slot
/// stand together in one place), lights them from the camera
/// and lets the user orbit (drag), zoom (wheel or pinch) and reset (double-click).
/// A page can hold several viewers: html_viewer_script() once, then one
/// html_view_fragment() per viewer (sartor report does this).
///
/// Status for tests and tools: each viewer's element gets data-status="ok" once it
/// has drawn, or "error: ..." (also shown on the page); any script error also
/// turns the document title into "error: ...".

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "modeling/core/types.h"

namespace sartor::modeling {

/// One mesh of a viewer.
struct ViewMesh {
  std::string name;  ///< shown in the legend (any text; it is escaped)
  TriMesh mesh;      ///< #V by 3 finite positions (mm), #F by 3 indices in [0, #V)
  /// Place in the row: meshes with the same slot (>= 0) are drawn together where
  /// they are (a body and its garment); -1 gives the mesh a place of its own.
  int slot = -1;
  /// Palette colour (0 is skin, 1 blue, 2 green, ...); -1 for the mesh's position
  /// in the list.
  int colour = -1;
};

/// Options of the viewer.
struct HtmlViewOptions {
  std::string title = "sartor view";  ///< page title and heading
  /// Meshes with more vertices than this are embedded as 16-bit positions
  /// quantised over their bounding box (2 m / 65535 = 0.03 mm steps) instead of
  /// float32, which halves the page for big scans.
  std::size_t quantise_above_vertices = 100'000;
  int width_px = 960;   ///< canvas width in CSS pixels (it shrinks to fit the window)
  int height_px = 640;  ///< canvas height in CSS pixels
};

/// \brief The viewer's script (a <script> element defining sartorViewer), to put
/// once in a page before any html_view_fragment.
std::string html_viewer_script();

/// \brief The viewer's style sheet (the CSS text, without the <style> element) for
/// a page's head.
std::string html_viewer_style();

/// \brief The head of a self-contained page up to and including <body>: charset,
/// a Content-Security-Policy that allows only inline script and style (so nothing
/// can be fetched), the title and `style` (CSS text).
std::string html_page_head(const std::string& title, const std::string& style);

/// \brief Text escaped for HTML content and attribute values.
std::string escape_html(std::string_view text);

/// \brief A JSON document as text safe inside a <script> element ("</" escaped).
std::string json_for_script(const nlohmann::json& doc);

/// \brief One viewer (a <figure> with the canvas, the embedded meshes, a legend
/// and the call that starts it). `element_id` must be unique in the page and made
/// of letters, digits, '-' and '_'.
/// \throw InvalidInputError for no meshes, a mesh without triangles, a
/// non-finite or over-large vertex, a face index outside its vertices, or a bad
/// element_id.
std::string html_view_fragment(const std::vector<ViewMesh>& meshes,
                               const std::string& element_id,
                               const HtmlViewOptions& opts = {});

/// \brief A complete HTML page: the script and one viewer of `meshes`.
/// \throw InvalidInputError as html_view_fragment.
std::string html_view_page(const std::vector<ViewMesh>& meshes, const HtmlViewOptions& opts = {});

}  // namespace sartor::modeling
