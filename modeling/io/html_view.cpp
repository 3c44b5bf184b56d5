#include "modeling/io/html_view.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <string_view>
#include <type_traits>

#include "modeling/core/errors.h"

namespace sartor::modeling {
namespace {

using json = nlohmann::json;

// ---- encoding ----------------------------------------------------------------

std::string base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 3 <= bytes.size(); i += 3) {
    const std::uint32_t v = (static_cast<unsigned char>(bytes[i]) << 16) |
                            (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                            static_cast<unsigned char>(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out.push_back(kAlphabet[(v >> s) & 63]);
  }
  const std::size_t rest = bytes.size() - i;
  if (rest > 0) {
    std::uint32_t v = static_cast<unsigned char>(bytes[i]) << 16;
    if (rest == 2) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out.push_back(kAlphabet[(v >> 18) & 63]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(rest == 2 ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

// Typed arrays in the browser read the platform's byte order, which is little
// endian on every platform a browser runs on; the bytes are written that way.
template <typename T>
void append_le(std::string& out, T value) {
  using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint16_t>;
  U u = std::bit_cast<U>(value);
  for (std::size_t b = 0; b < sizeof(U); ++b) out.push_back(static_cast<char>((u >> (8 * b)) & 0xff));
}

// Distinct, print-friendly colours for up to eight meshes side by side, then again.
constexpr std::array<std::array<int, 3>, 8> kPalette{{{0xc8, 0x9f, 0x86},
                                                      {0x6f, 0x95, 0xc4},
                                                      {0x8d, 0xb5, 0x72},
                                                      {0xd9, 0x8b, 0x5f},
                                                      {0xa5, 0x86, 0xc0},
                                                      {0xd4, 0xb9, 0x4e},
                                                      {0x5f, 0xb3, 0xad},
                                                      {0xc7, 0x76, 0x8e}}};

std::size_t palette_index(const ViewMesh& m, std::size_t i) {
  return (m.colour >= 0 ? static_cast<std::size_t>(m.colour) : i) % kPalette.size();
}

void check_mesh(const ViewMesh& m, std::size_t i) {
  const std::string label = m.name.empty() ? fmt::format("mesh {}", i) : m.name;
  const Eigen::Index nv = m.mesh.vertices.rows();
  if (m.mesh.faces.rows() == 0 || nv == 0)
    throw InvalidInputError(fmt::format("{}: nothing to show: {} vertices and {} triangles", label,
                                        nv, m.mesh.faces.rows()));
  constexpr double kFloatMax = std::numeric_limits<float>::max();
  for (Eigen::Index v = 0; v < nv; ++v) {
    if (!m.mesh.vertices.row(v).allFinite() ||
        m.mesh.vertices.row(v).cwiseAbs().maxCoeff() > kFloatMax)
      throw InvalidInputError(fmt::format("{}: vertex {} is not a finite float", label, v));
  }
  if (m.mesh.faces.minCoeff() < 0 || m.mesh.faces.maxCoeff() >= nv)
    throw InvalidInputError(
        fmt::format("{}: a face index lies outside its {} vertices", label, nv));
}

json mesh_json(const ViewMesh& m, std::size_t i, const HtmlViewOptions& opts) {
  const Points& v = m.mesh.vertices;
  const Eigen::RowVector3d lo = v.colwise().minCoeff(), hi = v.colwise().maxCoeff();
  const bool quantise = static_cast<std::size_t>(v.rows()) > opts.quantise_above_vertices;
  std::string pos;
  pos.reserve(static_cast<std::size_t>(v.rows()) * 3 * (quantise ? 2 : 4));
  for (Eigen::Index r = 0; r < v.rows(); ++r) {
    for (int a = 0; a < 3; ++a) {
      if (quantise) {
        const double span = hi[a] - lo[a];
        const double t = span > 0 ? (v(r, a) - lo[a]) / span : 0.0;
        append_le(pos, static_cast<std::uint16_t>(std::lround(std::clamp(t, 0.0, 1.0) * 65535)));
      } else {
        append_le(pos, static_cast<float>(v(r, a)));
      }
    }
  }
  // 16-bit indices while they fit (a body has 4,434 vertices): a third off the page.
  const bool short_indices = v.rows() <= 65536;
  std::string idx;
  idx.reserve(static_cast<std::size_t>(m.mesh.faces.size()) * (short_indices ? 2 : 4));
  for (Eigen::Index f = 0; f < m.mesh.faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      if (short_indices) append_le(idx, static_cast<std::uint16_t>(m.mesh.faces(f, c)));
      else append_le(idx, static_cast<std::uint32_t>(m.mesh.faces(f, c)));
    }
  const auto& rgb = kPalette[palette_index(m, i)];
  return json{{"name", m.name},
              {"vertices", v.rows()},
              {"triangles", m.mesh.faces.rows()},
              {"slot", m.slot < 0 ? -1 : m.slot},
              {"encoding", quantise ? "u16" : "f32"},
              {"index_encoding", short_indices ? "u16" : "u32"},
              {"lo", {lo[0], lo[1], lo[2]}},
              {"hi", {hi[0], hi[1], hi[2]}},
              {"colour", {rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0}},
              {"positions", base64(pos)},
              {"indices", base64(idx)}};
}

constexpr std::string_view kStyle = R"CSS(
body { font: 15px/1.4 system-ui, sans-serif; margin: 16px; color: #222; background: #fff; }
h1 { font-size: 20px; margin: 0 0 8px; }
.sartor-viewer { margin: 0 0 16px; }
.sartor-viewer canvas { display: block; max-width: 100%; background: #f4f4f4;
  border: 1px solid #ddd; touch-action: none; cursor: grab; }
.sartor-viewer figcaption { font-size: 13px; color: #555; margin-top: 4px; }
.sartor-legend { list-style: none; padding: 0; margin: 0 0 2px; }
.sartor-legend li { display: inline-block; margin-right: 14px; }
.sartor-swatch { display: inline-block; width: 11px; height: 11px; margin-right: 5px;
  border: 1px solid #888; vertical-align: -1px; }
.sartor-errors { color: #a00; white-space: pre-wrap; }
)CSS";

// The viewer. Hand-written WebGL (2, or 1 with 32-bit indices): smooth normals
// computed here from the triangles, a headlight plus a key light fixed to the
// camera, an orbit camera about the scene centre with z up.
constexpr std::string_view kScript = R"JS(
(function () {
  'use strict';
  if (window.sartorViewer) return;

  function reportError(message) {
    document.title = 'error: ' + message;
    let box = document.getElementById('sartor-errors');
    if (!box) {
      box = document.createElement('pre');
      box.id = 'sartor-errors';
      box.className = 'sartor-errors';
      (document.body || document.documentElement).appendChild(box);
    }
    box.textContent += message + '\n';
  }
  window.addEventListener('error', function (e) { reportError(e.message || String(e.error)); });
  window.addEventListener('unhandledrejection', function (e) { reportError(String(e.reason)); });

  function decodeBase64(text) {
    const bin = atob(text);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) out[i] = bin.charCodeAt(i);
    return out;
  }

  function positionsOf(m) {
    const bytes = decodeBase64(m.positions);
    if (m.encoding === 'f32') return new Float32Array(bytes.buffer, 0, m.vertices * 3);
    if (m.encoding !== 'u16') throw new Error(m.name + ': unknown encoding ' + m.encoding);
    const q = new Uint16Array(bytes.buffer, 0, m.vertices * 3);
    const p = new Float32Array(q.length);
    for (let i = 0; i < q.length; ++i) {
      const a = i % 3;
      p[i] = m.lo[a] + (m.hi[a] - m.lo[a]) * (q[i] / 65535);
    }
    return p;
  }

  // Area-weighted vertex normals.
  function normalsOf(p, idx) {
    const n = new Float32Array(p.length);
    for (let t = 0; t < idx.length; t += 3) {
      const a = 3 * idx[t], b = 3 * idx[t + 1], c = 3 * idx[t + 2];
      const ux = p[b] - p[a], uy = p[b + 1] - p[a + 1], uz = p[b + 2] - p[a + 2];
      const vx = p[c] - p[a], vy = p[c + 1] - p[a + 1], vz = p[c + 2] - p[a + 2];
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      for (const k of [a, b, c]) { n[k] += nx; n[k + 1] += ny; n[k + 2] += nz; }
    }
    for (let i = 0; i < n.length; i += 3) {
      const len = Math.hypot(n[i], n[i + 1], n[i + 2]);
      if (len > 0) { n[i] /= len; n[i + 1] /= len; n[i + 2] /= len; } else { n[i + 2] = 1; }
    }
    return n;
  }

  // Column-major 4x4 matrices, as WebGL wants them.
  function perspective(fovy, aspect, near, far) {
    const t = 1 / Math.tan(fovy / 2);
    return new Float32Array([t / aspect, 0, 0, 0, 0, t, 0, 0,
                             0, 0, (far + near) / (near - far), -1,
                             0, 0, 2 * far * near / (near - far), 0]);
  }
  function normalize(v) { const l = Math.hypot(v[0], v[1], v[2]); return [v[0] / l, v[1] / l, v[2] / l]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function lookAt(eye, centre, up) {
    const z = normalize([eye[0] - centre[0], eye[1] - centre[1], eye[2] - centre[2]]);
    const x = normalize(cross(up, z));
    const y = cross(z, x);
    return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
                             -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
  }

  const kVertex = [
    'attribute vec3 aPos;', 'attribute vec3 aNormal;',
    'uniform mat4 uProj;', 'uniform mat4 uView;', 'uniform vec3 uOffset;',
    'varying vec3 vNormal;', 'varying vec3 vPosView;',
    'void main() {',
    '  vec4 pv = uView * vec4(aPos + uOffset, 1.0);',
    '  vPosView = pv.xyz;',
    '  vNormal = (uView * vec4(aNormal, 0.0)).xyz;',
    '  gl_Position = uProj * pv;',
    '}'].join('\n');
  const kFragment = [
    'precision mediump float;',
    'uniform vec3 uColour;',
    'varying vec3 vNormal;', 'varying vec3 vPosView;',
    'void main() {',
    '  vec3 n = normalize(vNormal);',
    '  vec3 v = normalize(-vPosView);',
    '  if (dot(n, v) < 0.0) n = -n;',
    '  vec3 key = normalize(vec3(0.45, 0.6, 0.65));',
    '  float head = max(dot(n, v), 0.0);',
    '  float k = max(dot(n, key), 0.0);',
    '  float spec = pow(max(dot(n, normalize(key + v)), 0.0), 40.0) * 0.12;',
    '  vec3 c = uColour * (0.28 + 0.5 * head + 0.32 * k) + vec3(spec);',
    '  gl_FragColor = vec4(min(c, vec3(1.0)), 1.0);',
    '}'].join('\n');

  function compile(gl, type, source) {
    const s = gl.createShader(type);
    gl.shaderSource(s, source);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error('shader: ' + gl.getShaderInfoLog(s));
    return s;
  }

  function start(root) {
    const canvas = root.querySelector('canvas');
    const data = JSON.parse(document.getElementById(root.id + '-data').textContent);
    const attrs = { antialias: true, preserveDrawingBuffer: true };
    let gl = canvas.getContext('webgl2', attrs);
    if (!gl) {
      gl = canvas.getContext('webgl', attrs) || canvas.getContext('experimental-webgl', attrs);
      if (!gl) throw new Error('this browser has no WebGL');
      if (!gl.getExtension('OES_element_index_uint')) throw new Error('WebGL without 32-bit indices');
    }
    const prog = gl.createProgram();
    gl.attachShader(prog, compile(gl, gl.VERTEX_SHADER, kVertex));
    gl.attachShader(prog, compile(gl, gl.FRAGMENT_SHADER, kFragment));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) throw new Error('program: ' + gl.getProgramInfoLog(prog));
    const loc = {
      pos: gl.getAttribLocation(prog, 'aPos'), normal: gl.getAttribLocation(prog, 'aNormal'),
      proj: gl.getUniformLocation(prog, 'uProj'), view: gl.getUniformLocation(prog, 'uView'),
      offset: gl.getUniformLocation(prog, 'uOffset'), colour: gl.getUniformLocation(prog, 'uColour')
    };

    // Side by side along +y (screen right seen from the front), each place centred
    // in x, heights kept (bodies stand on z = 0). Meshes of one slot share a place.
    const meshes = [];
    const places = [], bySlot = new Map();
    for (const m of data.meshes) {
      let place = m.slot >= 0 ? bySlot.get(m.slot) : undefined;
      if (!place) {
        place = { lo: m.lo.slice(), hi: m.hi.slice(), members: [] };
        places.push(place);
        if (m.slot >= 0) bySlot.set(m.slot, place);
      }
      for (let a = 0; a < 3; ++a) {
        place.lo[a] = Math.min(place.lo[a], m.lo[a]);
        place.hi[a] = Math.max(place.hi[a], m.hi[a]);
      }
      place.members.push(m);
    }
    let cursor = 0, gap = 0;
    for (const pl of places) gap = Math.max(gap, 0.15 * Math.max(pl.hi[0] - pl.lo[0], pl.hi[1] - pl.lo[1]));
    for (const pl of places) {
      pl.offset = [-(pl.lo[0] + pl.hi[0]) / 2, cursor - pl.lo[1], 0];
      cursor += (pl.hi[1] - pl.lo[1]) + gap;
    }
    for (const pl of places) for (const m of pl.members) m.offset = pl.offset;
    for (const m of data.meshes) {
      const p = positionsOf(m);
      const short = m.index_encoding === 'u16';
      const idxBytes = decodeBase64(m.indices).buffer;
      const idx = short ? new Uint16Array(idxBytes, 0, m.triangles * 3)
                        : new Uint32Array(idxBytes, 0, m.triangles * 3);
      const n = normalsOf(p, idx);
      const buffer = function (target, array) {
        const b = gl.createBuffer();
        gl.bindBuffer(target, b);
        gl.bufferData(target, array, gl.STATIC_DRAW);
        return b;
      };
      meshes.push({
        pos: buffer(gl.ARRAY_BUFFER, p), normal: buffer(gl.ARRAY_BUFFER, n),
        idx: buffer(gl.ELEMENT_ARRAY_BUFFER, idx), count: idx.length, colour: m.colour,
        type: short ? gl.UNSIGNED_SHORT : gl.UNSIGNED_INT,
        offset: m.offset, lo: m.lo, hi: m.hi
      });
    }
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (const pl of places) pl.offset[1] -= (cursor - gap) / 2;
    for (const m of meshes) {
      for (let a = 0; a < 3; ++a) {
        lo[a] = Math.min(lo[a], m.lo[a] + m.offset[a]);
        hi[a] = Math.max(hi[a], m.hi[a] + m.offset[a]);
      }
    }
    const target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    const radius = Math.max(1e-6, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
    const fovy = 35 * Math.PI / 180;
    const view = { az: 0, el: 0.12, zoom: 1 };
    const reset = function () { view.az = 0; view.el = 0.12; view.zoom = 1; };

    function draw() {
      const dpr = window.devicePixelRatio || 1;
      const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
      const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
      if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
      const aspect = w / h;
      // Fit the scene's front face (its y and z extent) with a 6% margin, from
      // in front of its nearest point.
      const tanY = Math.tan(fovy / 2), tanX = tanY * aspect;
      const fit = Math.max((hi[2] - lo[2]) / 2 / tanY, (hi[1] - lo[1]) / 2 / tanX);
      const dist = view.zoom * (1.06 * fit + (hi[0] - lo[0]) / 2);
      const eye = [target[0] + dist * Math.cos(view.el) * Math.cos(view.az),
                   target[1] + dist * Math.cos(view.el) * Math.sin(view.az),
                   target[2] + dist * Math.sin(view.el)];
      gl.viewport(0, 0, w, h);
      gl.clearColor(0.957, 0.957, 0.957, 1);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
      gl.enable(gl.DEPTH_TEST);
      gl.useProgram(prog);
      gl.uniformMatrix4fv(loc.proj, false,
                          perspective(fovy, aspect, Math.max(dist - 2 * radius, dist * 0.01), dist + 2 * radius));
      gl.uniformMatrix4fv(loc.view, false, lookAt(eye, target, [0, 0, 1]));
      for (const m of meshes) {
        gl.uniform3fv(loc.offset, m.offset);
        gl.uniform3fv(loc.colour, m.colour);
        gl.bindBuffer(gl.ARRAY_BUFFER, m.pos);
        gl.enableVertexAttribArray(loc.pos);
        gl.vertexAttribPointer(loc.pos, 3, gl.FLOAT, false, 0, 0);
        gl.bindBuffer(gl.ARRAY_BUFFER, m.normal);
        gl.enableVertexAttribArray(loc.normal);
        gl.vertexAttribPointer(loc.normal, 3, gl.FLOAT, false, 0, 0);
        gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.idx);
        gl.drawElements(gl.TRIANGLES, m.count, m.type, 0);
      }
      const err = gl.getError();
      if (err !== gl.NO_ERROR) throw new Error('WebGL error ' + err);
    }
    let pending = false;
    function redraw() {
      if (pending) return;
      pending = true;
      requestAnimationFrame(function () { pending = false; draw(); });
    }

    // Orbit with one pointer, pinch-zoom with two, wheel zoom, double-click reset.
    const pointers = new Map();
    let pinch = 0;
    canvas.addEventListener('pointerdown', function (e) {
      canvas.setPointerCapture(e.pointerId);
      pointers.set(e.pointerId, [e.clientX, e.clientY]);
    });
    canvas.addEventListener('pointermove', function (e) {
      const last = pointers.get(e.pointerId);
      if (!last) return;
      if (pointers.size === 1) {
        view.az -= (e.clientX - last[0]) * 0.01;
        view.el = Math.max(-1.5, Math.min(1.5, view.el + (e.clientY - last[1]) * 0.01));
      }
      pointers.set(e.pointerId, [e.clientX, e.clientY]);
      if (pointers.size === 2) {
        const [a, b] = Array.from(pointers.values());
        const d = Math.hypot(a[0] - b[0], a[1] - b[1]);
        if (pinch > 0) view.zoom = Math.max(0.05, Math.min(20, view.zoom * pinch / d));
        pinch = d;
      }
      redraw();
    });
    const release = function (e) { pointers.delete(e.pointerId); pinch = 0; };
    canvas.addEventListener('pointerup', release);
    canvas.addEventListener('pointercancel', release);
    canvas.addEventListener('wheel', function (e) {
      e.preventDefault();
      view.zoom = Math.max(0.05, Math.min(20, view.zoom * Math.exp(e.deltaY * 0.001)));
      redraw();
    }, { passive: false });
    canvas.addEventListener('dblclick', function () { reset(); redraw(); });
    window.addEventListener('resize', redraw);

    draw();
    root.dataset.status = 'ok';
  }

  window.sartorViewer = function (id) {
    const root = document.getElementById(id);
    try {
      start(root);
    } catch (e) {
      root.dataset.status = 'error: ' + e.message;
      reportError(id + ': ' + e.message);
    }
  };
})();
)JS";

bool is_valid_id(const std::string& id) {
  if (id.empty()) return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_';
  });
}

}  // namespace

std::string escape_html(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out.push_back(c);
    }
  }
  return out;
}

// JSON inside a <script> element: "</" would end the element early.
std::string json_for_script(const json& doc) {
  std::string text = doc.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    out.push_back(text[i]);
    if (text[i] == '<' && i + 1 < text.size() && text[i + 1] == '/') out.push_back('\\');
  }
  return out;
}

std::string html_viewer_style() { return std::string(kStyle); }

std::string html_page_head(const std::string& title, const std::string& style) {
  // The policy makes "works offline" checkable: the page may run its own inline
  // script and style and nothing else, so nothing can be fetched.
  return fmt::format(
      "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
      "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
      "script-src 'unsafe-inline'; style-src 'unsafe-inline'\">\n"
      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
      "<title>{}</title>\n<style>{}</style>\n</head>\n<body>\n",
      escape_html(title), style);
}

std::string html_viewer_script() { return fmt::format("<script>{}</script>\n", kScript); }

std::string html_view_fragment(const std::vector<ViewMesh>& meshes, const std::string& element_id,
                               const HtmlViewOptions& opts) {
  if (!is_valid_id(element_id))
    throw InvalidInputError(fmt::format(
        "html_view_fragment: element id '{}' must be letters, digits, '-' and '_'", element_id));
  if (meshes.empty()) throw InvalidInputError("html_view_fragment: no meshes to show");
  if (opts.width_px < 16 || opts.height_px < 16)
    throw InvalidInputError(
        "Violated constraint: HtmlViewOptions::width_px >= 16 and height_px >= 16");
  json data{{"meshes", json::array()}};
  std::string legend;
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    check_mesh(meshes[i], i);
    data["meshes"].push_back(mesh_json(meshes[i], i, opts));
    const auto& rgb = kPalette[palette_index(meshes[i], i)];
    legend += fmt::format(
        "<li><span class=\"sartor-swatch\" style=\"background:#{:02x}{:02x}{:02x}\"></span>{} "
        "({} vertices, {} triangles)</li>",
        rgb[0], rgb[1], rgb[2], escape_html(meshes[i].name), meshes[i].mesh.vertices.rows(),
        meshes[i].mesh.faces.rows());
  }
  return fmt::format(
      "<figure class=\"sartor-viewer\" id=\"{0}\" data-status=\"loading\">\n"
      "<canvas width=\"{1}\" height=\"{2}\" style=\"width:{1}px;height:{2}px\"></canvas>\n"
      "<figcaption><ul class=\"sartor-legend\">{3}</ul>Drag to turn, wheel or pinch to zoom, "
      "double-click to reset.</figcaption>\n"
      "<script type=\"application/json\" id=\"{0}-data\">{4}</script>\n"
      "<script>sartorViewer(\"{0}\");</script>\n"
      "</figure>\n",
      element_id, opts.width_px, opts.height_px, legend, json_for_script(data));
}

std::string html_view_page(const std::vector<ViewMesh>& meshes, const HtmlViewOptions& opts) {
  const std::string fragment = html_view_fragment(meshes, "sartor-view", opts);
  return fmt::format("{}<h1>{}</h1>\n{}{}</body>\n</html>\n", html_page_head(opts.title, std::string(kStyle)),
                     escape_html(opts.title), html_viewer_script(), fragment);
}

}  // namespace sartor::modeling
