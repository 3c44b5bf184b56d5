#include "modeling/scan/filter_noise.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "modeling/core/errors.h"

namespace sartor::modeling {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
constexpr int kMaxNeighbours = 16;
// Components smaller than this are reported as isolated points, larger ones as
// noise clusters.
constexpr std::size_t kClusterReportMin = 20;
// The spacing is first estimated on every kSubsample-th point: on a surface the
// k-NN distance grows with the square root of the thinning.
constexpr std::size_t kSubsample = 16;

void validate(const FilterNoiseOptions& o) {
  auto check = [](bool ok, const char* what) {
    if (!ok) throw InvalidInputError(std::string("Violated constraint: FilterNoiseOptions::") + what);
  };
  check(o.neighbours >= 3 && o.neighbours <= kMaxNeighbours, "neighbours in [3, 16]");
  check(std::isfinite(o.near_full_spacing) && o.near_full_spacing > 0, "near_full_spacing > 0");
  check(std::isfinite(o.near_zero_spacing) && o.near_zero_spacing > o.near_full_spacing,
        "near_zero_spacing > near_full_spacing");
  check(std::isfinite(o.max_link_mm) && o.max_link_mm > 0, "max_link_mm > 0");
  check(std::isfinite(o.part_gap_mm) && o.part_gap_mm >= 0, "part_gap_mm >= 0");
  check(std::isfinite(o.floor_half_thickness_mm) && o.floor_half_thickness_mm > 0,
        "floor_half_thickness_mm > 0");
  check(std::isfinite(o.floor_margin_mm) && o.floor_margin_mm >= 0, "floor_margin_mm >= 0");
  check(std::isfinite(o.outlier_margin_mm) && o.outlier_margin_mm > 0, "outlier_margin_mm > 0");
}

// q-quantile (0..1) of v; reorders v.
double quantile_inplace(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
double quantile(std::vector<double> v, double q) { return quantile_inplace(v, q); }

// ---- a uniform grid of sorted cells -------------------------------------------
// Points are quantised to 16 bits per axis over their bounding box (a few hundredths
// of a millimetre for a booth-sized box) and sorted by cell (ix, iy, iz), so each
// cell is a contiguous run and a column's cells are consecutive in iz. The grid's
// axes are the input's (y, z, x): columns then run along x, which crosses a
// standing body's mostly vertical surface in few points (columns along z would run
// down whole walls).
struct Rec {
  std::uint16_t x, y, z;  // quanta along the grid's axes from its corner
};

struct Grid {
  static constexpr int kAxes[3] = {1, 2, 0};
  double lo[3] = {0, 0, 0};  // box corner, input axes kAxes[a]
  double quantum = 1;        // mm per quantum
  double cell = 1;           // mm
  float cells_per_quantum = 1;
  int nx = 1, ny = 1, nz = 1;
  std::unique_ptr<Rec[]> pts;                 // sorted by cell
  std::size_t n = 0;
  std::vector<std::uint32_t> cell_start;      // cell -> first record (#cells + 1)
  std::vector<std::int32_t> cell_iz;          // cell -> layer
  std::vector<std::uint32_t> col_cell_start;  // column ix ny + iy -> first cell (nx ny + 1)

  std::size_t size() const { return n; }
  std::size_t cells() const { return cell_iz.size(); }
  std::size_t column(int cx, int cy) const {
    return static_cast<std::size_t>(cx) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(cy);
  }
  int ix(const Rec& r) const { return std::min(nx - 1, static_cast<int>(static_cast<float>(r.x) * cells_per_quantum)); }
  int iy(const Rec& r) const { return std::min(ny - 1, static_cast<int>(static_cast<float>(r.y) * cells_per_quantum)); }
  int iz(const Rec& r) const { return std::min(nz - 1, static_cast<int>(static_cast<float>(r.z) * cells_per_quantum)); }
  Rec quantise(const Points& p, std::size_t i) const {
    const auto q = [&](int a) {
      const double t = std::round((p(static_cast<Eigen::Index>(i), kAxes[a]) - lo[a]) / quantum);
      return static_cast<std::uint16_t>(std::clamp(t, 0.0, 65535.0));
    };
    return Rec{q(0), q(1), q(2)};
  }
  // The cell holding a record, or kNone.
  std::uint32_t find_cell(const Rec& r) const {
    const std::size_t col = column(ix(r), iy(r));
    const auto b = cell_iz.begin() + col_cell_start[col], e = cell_iz.begin() + col_cell_start[col + 1];
    const auto it = std::lower_bound(b, e, iz(r));
    return it != e && *it == iz(r) ? static_cast<std::uint32_t>(it - cell_iz.begin()) : kNone;
  }
};

// Squared distance of two records in quanta^2.
inline float dist2(const Rec& a, const Rec& b) {
  const auto dx = static_cast<float>(static_cast<int>(a.x) - static_cast<int>(b.x));
  const auto dy = static_cast<float>(static_cast<int>(a.y) - static_cast<int>(b.y));
  const auto dz = static_cast<float>(static_cast<int>(a.z) - static_cast<int>(b.z));
  return dx * dx + dy * dy + dz * dz;
}

// Grid of the points `idx` of `p` with cells of at least `cell` mm (grown when
// the box would need too many columns).
Grid build_grid(const Points& p, const std::vector<std::uint32_t>& idx, double cell) {
  Grid g;
  const std::size_t n = idx.size();
  double hi[3];
  for (int a = 0; a < 3; ++a) {
    g.lo[a] = std::numeric_limits<double>::infinity();
    hi[a] = -g.lo[a];
  }
  for (const auto i : idx)
    for (int a = 0; a < 3; ++a) {
      g.lo[a] = std::min(g.lo[a], p(i, Grid::kAxes[a]));
      hi[a] = std::max(hi[a], p(i, Grid::kAxes[a]));
    }
  if (n == 0)
    for (int a = 0; a < 3; ++a) g.lo[a] = hi[a] = 0;
  const double span = std::max({hi[0] - g.lo[0], hi[1] - g.lo[1], hi[2] - g.lo[2], 1e-9});
  g.quantum = span / 65535;
  cell = std::max(cell, 2 * g.quantum);
  constexpr double kMaxColumns = 4.0e6;
  while ((span / cell + 1) * (span / cell + 1) > kMaxColumns) cell *= 1.5;
  g.cell = cell;
  g.cells_per_quantum = static_cast<float>(g.quantum / cell);
  g.nx = static_cast<int>((hi[0] - g.lo[0]) / cell) + 2;
  g.ny = static_cast<int>((hi[1] - g.lo[1]) / cell) + 2;
  g.nz = static_cast<int>((hi[2] - g.lo[2]) / cell) + 2;

  // One counting sort by column straight from the input (scattered from the back,
  // each column's end as its cursor), then a sort along x within each column
  // (mostly a few points: insertion sort).
  const std::size_t ncol = static_cast<std::size_t>(g.nx) * static_cast<std::size_t>(g.ny);
  std::vector<std::uint32_t> col_start(ncol + 1, 0);
  for (const auto i : idx) {
    const Rec r = g.quantise(p, i);
    ++col_start[g.column(g.ix(r), g.iy(r)) + 1];
  }
  for (std::size_t c = 1; c <= ncol; ++c) col_start[c] += col_start[c - 1];
  g.n = n;
  g.pts.reset(new Rec[n]);  // uninitialised: the scatter writes every record
  for (std::size_t k = n; k-- > 0;) {
    const Rec r = g.quantise(p, idx[k]);
    g.pts[--col_start[g.column(g.ix(r), g.iy(r)) + 1]] = r;
  }
  for (std::size_t c = 0; c < ncol; ++c) col_start[c] = col_start[c + 1];
  col_start[ncol] = static_cast<std::uint32_t>(n);
  for (std::size_t c = 0; c < ncol; ++c) {
    Rec* b0 = g.pts.get() + col_start[c];
    Rec* b1 = g.pts.get() + col_start[c + 1];
    if (b1 - b0 > 32) {
      std::sort(b0, b1, [](const Rec& u, const Rec& v) { return u.z < v.z; });
      continue;
    }
    for (Rec* i = b0 + 1; i < b1; ++i) {
      const Rec r = *i;
      Rec* j = i;
      for (; j > b0 && (j - 1)->z > r.z; --j) *j = *(j - 1);
      *j = r;
    }
  }

  g.col_cell_start.assign(ncol + 1, 0);
  g.cell_start.reserve(n / 3 + 2);
  g.cell_iz.reserve(n / 3 + 1);
  for (std::size_t c = 0; c < ncol; ++c) {
    g.col_cell_start[c] = static_cast<std::uint32_t>(g.cell_iz.size());
    int prev = -1;
    for (std::uint32_t s = col_start[c]; s < col_start[c + 1]; ++s) {
      const int z = g.iz(g.pts[s]);
      if (z != prev) {
        g.cell_start.push_back(s);
        g.cell_iz.push_back(z);
        prev = z;
      }
    }
  }
  g.col_cell_start[ncol] = static_cast<std::uint32_t>(g.cell_iz.size());
  g.cell_start.push_back(static_cast<std::uint32_t>(n));
  return g;
}

// The k-th nearest neighbour distance (mm) of record q, searching `reach` cells
// about it (exact up to reach cells), or NaN when fewer than k points lie that close.
double kth_distance(const Grid& g, std::uint32_t q, int k, int reach) {
  std::array<float, kMaxNeighbours> best;
  best.fill(std::numeric_limits<float>::infinity());
  const Rec& rq = g.pts[q];
  const int cx = g.ix(rq), cy = g.iy(rq), cz = g.iz(rq);
  const double r_q = reach * g.cell / g.quantum;
  const auto r2 = static_cast<float>(r_q * r_q);
  for (int ax = std::max(0, cx - reach); ax <= std::min(g.nx - 1, cx + reach); ++ax)
    for (int ay = std::max(0, cy - reach); ay <= std::min(g.ny - 1, cy + reach); ++ay) {
      const std::size_t col = g.column(ax, ay);
      const auto e = g.cell_iz.begin() + g.col_cell_start[col + 1];
      auto it = std::lower_bound(g.cell_iz.begin() + g.col_cell_start[col], e, cz - reach);
      for (; it != e && *it <= cz + reach; ++it) {
        const auto c = static_cast<std::size_t>(it - g.cell_iz.begin());
        for (std::uint32_t s = g.cell_start[c]; s < g.cell_start[c + 1]; ++s) {
          if (s == q) continue;
          const float d = dist2(g.pts[s], rq);
          if (d > r2 || d >= best[static_cast<std::size_t>(k - 1)]) continue;
          int r = k - 1;
          while (r > 0 && best[static_cast<std::size_t>(r - 1)] > d) {
            best[static_cast<std::size_t>(r)] = best[static_cast<std::size_t>(r - 1)];
            --r;
          }
          best[static_cast<std::size_t>(r)] = d;
        }
      }
    }
  const float d = best[static_cast<std::size_t>(k - 1)];
  return std::isfinite(d) ? std::sqrt(static_cast<double>(d)) * g.quantum : std::numeric_limits<double>::quiet_NaN();
}

// k-NN distances of about `samples` records spread evenly over the grid (records
// are in cell order, so an even stride spreads over space).
std::vector<double> sample_kth(const Grid& g, int k, int reach, std::size_t samples) {
  std::vector<double> d;
  if (g.size() == 0) return d;
  const std::size_t step = std::max<std::size_t>(1, g.size() / samples);
  d.reserve(g.size() / step + 1);
  for (std::size_t s = step / 2; s < g.size(); s += step) d.push_back(kth_distance(g, static_cast<std::uint32_t>(s), k, reach));
  return d;
}

// Median with NaN (beyond the search) counting as larger than everything.
double median_far_last(std::vector<double> v) {
  for (double& d : v)
    if (!std::isfinite(d)) d = std::numeric_limits<double>::infinity();
  return quantile_inplace(v, 0.5);
}

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t a) {
    while (parent[a] != a) {
      parent[a] = parent[parent[a]];
      a = parent[a];
    }
    return a;
  }
  // Joins two distinct roots; the smaller index becomes the root.
  void link_roots(std::uint32_t a, std::uint32_t b) {
    if (a < b) std::swap(a, b);
    parent[a] = b;
  }
};

// Tight bounding box of each cell's records, in quanta.
struct Box {
  std::uint16_t lo[3], hi[3];
};
std::vector<Box> cell_boxes(const Grid& g) {
  std::vector<Box> boxes(g.cells());
  for (std::size_t c = 0; c < g.cells(); ++c) {
    Box b{{65535, 65535, 65535}, {0, 0, 0}};
    for (std::uint32_t s = g.cell_start[c]; s < g.cell_start[c + 1]; ++s) {
      const Rec& r = g.pts[s];
      b.lo[0] = std::min(b.lo[0], r.x);
      b.lo[1] = std::min(b.lo[1], r.y);
      b.lo[2] = std::min(b.lo[2], r.z);
      b.hi[0] = std::max(b.hi[0], r.x);
      b.hi[1] = std::max(b.hi[1], r.y);
      b.hi[2] = std::max(b.hi[2], r.z);
    }
    boxes[c] = b;
  }
  return boxes;
}

inline float box_gap2(const Box& a, const Box& b) {
  float s = 0;
  for (int i = 0; i < 3; ++i) {
    const int d = std::max({0, static_cast<int>(a.lo[i]) - static_cast<int>(b.hi[i]),
                            static_cast<int>(b.lo[i]) - static_cast<int>(a.hi[i])});
    s += static_cast<float>(d) * static_cast<float>(d);
  }
  return s;
}

// Whether any point of cell a lies within sqrt(r2) quanta of a point of cell b.
bool cells_linked(const Grid& g, std::uint32_t a, std::uint32_t b, float r2) {
  for (std::uint32_t i = g.cell_start[a]; i < g.cell_start[a + 1]; ++i)
    for (std::uint32_t j = g.cell_start[b]; j < g.cell_start[b + 1]; ++j)
      if (dist2(g.pts[i], g.pts[j]) <= r2) return true;
  return false;
}

// Wang, Chang & Yuen §4.1, rule 1 on cells of side at most L / sqrt(3): the
// points of a cell are pairwise near, so a cell is one unit; two cells join when
// any pair of their points is near. Near pairs can lie up to two cells apart on
// each axis, except across the (2, 2, 2) corners. Each column's cells are walked
// in iz order with a cursor into each neighbouring column.
void link_cells(const Grid& g, const std::vector<Box>& boxes, float r2, UnionFind& uf) {
  // The half of the 5 x 5 neighbourhood of columns ahead of this one (with the
  // column itself, whose cells ahead in iz are taken).
  static constexpr std::array<std::pair<int, int>, 13> kAhead{
      {{0, 0}, {0, 1}, {0, 2}, {1, -2}, {1, -1}, {1, 0}, {1, 1}, {1, 2}, {2, -2}, {2, -1}, {2, 0}, {2, 1}, {2, 2}}};
  std::array<std::uint32_t, 13> cur{}, end{};
  for (int cx = 0; cx < g.nx; ++cx)
    for (int cy = 0; cy < g.ny; ++cy) {
      const std::size_t col = g.column(cx, cy);
      const std::uint32_t c0 = g.col_cell_start[col], c1 = g.col_cell_start[col + 1];
      if (c0 == c1) continue;
      int active = 0;
      std::array<int, 13> which{};
      for (int j = 0; j < 13; ++j) {
        const int ax = cx + kAhead[static_cast<std::size_t>(j)].first, ay = cy + kAhead[static_cast<std::size_t>(j)].second;
        if (ax >= g.nx || ay < 0 || ay >= g.ny) continue;
        const std::size_t nb = g.column(ax, ay);
        if (g.col_cell_start[nb] == g.col_cell_start[nb + 1]) continue;
        cur[static_cast<std::size_t>(active)] = g.col_cell_start[nb];
        end[static_cast<std::size_t>(active)] = g.col_cell_start[nb + 1];
        which[static_cast<std::size_t>(active)] = j;
        ++active;
      }
      for (std::uint32_t a = c0; a < c1; ++a) {
        const int cz = g.cell_iz[a];
        std::uint32_t ra = uf.find(a);
        for (int t = 0; t < active; ++t) {
          const auto tt = static_cast<std::size_t>(t);
          const auto [dx, dy] = kAhead[static_cast<std::size_t>(which[tt])];
          const bool self = dx == 0 && dy == 0;
          const int zmin = self ? cz + 1 : cz - 2;
          while (cur[tt] < end[tt] && g.cell_iz[cur[tt]] < zmin) ++cur[tt];
          const bool corner = std::abs(dx) == 2 && std::abs(dy) == 2;
          for (std::uint32_t b = cur[tt]; b < end[tt] && g.cell_iz[b] <= cz + 2; ++b) {
            if (corner && std::abs(g.cell_iz[b] - cz) == 2) continue;
            const std::uint32_t rb = uf.find(b);
            if (ra == rb || box_gap2(boxes[a], boxes[b]) > r2 || !cells_linked(g, a, b, r2)) continue;
            uf.link_roots(ra, rb);
            ra = std::min(ra, rb);
          }
        }
      }
    }
}

// ---- the floor patch -------------------------------------------------------------
// A floor is a thin dense layer at the very bottom that reaches well outside the
// feet. Feet stand on it, so the layer also holds the lowest rim of the feet: a
// layer point stays when a point of the foot walls just above the layer lies within
// floor_margin_mm of it horizontally (walls rise from the floor; floor does not).
struct FloorResult {
  bool found = false;
  double z = 0;
  std::vector<std::uint32_t> floor;  // input indices
};

FloorResult find_floor(const Points& p, const std::vector<std::uint32_t>& idx,
                       const FilterNoiseOptions& o) {
  FloorResult res;
  if (idx.size() < 1000) return res;
  std::vector<double> sample;
  const std::size_t step = std::max<std::size_t>(1, idx.size() / 100'000);
  for (std::size_t k = 0; k < idx.size(); k += step) sample.push_back(p(idx[k], 2));
  const double zlow = quantile_inplace(sample, 1e-4);
  // The densest 2 mm layer in the bottom 60 mm ...
  constexpr double kBin = 2, kSpan = 60;
  std::array<std::size_t, static_cast<std::size_t>(kSpan / kBin)> hist{};
  for (const auto i : idx) {
    const double t = (p(i, 2) - zlow) / kBin;
    if (t >= 0 && t < static_cast<double>(hist.size())) ++hist[static_cast<std::size_t>(t)];
  }
  const auto peak = static_cast<double>(std::max_element(hist.begin(), hist.end()) - hist.begin());
  std::vector<double> near_peak;
  const double zc = zlow + (peak + 0.5) * kBin;
  for (const auto i : idx)
    if (std::abs(p(i, 2) - zc) <= kBin) near_peak.push_back(p(i, 2));
  const double zf = quantile_inplace(near_peak, 0.5);
  const double h = o.floor_half_thickness_mm;
  // ... must be the bottom: hardly anything below it.
  std::size_t below = 0;
  std::vector<std::uint32_t> layer, wall;
  constexpr double kWall = 15;  // height of the foot-wall band above the layer
  for (const auto i : idx) {
    const double z = p(i, 2);
    if (z < zf - h)
      ++below;
    else if (z <= zf + h)
      layer.push_back(i);
    else if (z <= zf + h + kWall)
      wall.push_back(i);
  }
  // A floor carries feet (walls above it) and is not the whole scan.
  constexpr std::size_t kMinWall = 50;
  if (layer.size() < o.floor_min_points || below > layer.size() / 50 + 10 || wall.size() < kMinWall ||
      layer.size() > idx.size() / 2)
    return res;

  // Wall points binned in square cells of floor_margin_mm (at least 1 mm).
  const double cell = std::max(1.0, o.floor_margin_mm);
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (const auto& set : {&layer, &wall})
    for (const auto i : *set)
      for (int a = 0; a < 2; ++a) {
        lo[a] = std::min(lo[a], p(i, a));
        hi[a] = std::max(hi[a], p(i, a));
      }
  const double c = std::max(cell, std::max(hi[0] - lo[0], hi[1] - lo[1]) / 4096);
  const int nx = static_cast<int>((hi[0] - lo[0]) / c) + 1, ny = static_cast<int>((hi[1] - lo[1]) / c) + 1;
  auto cell_of = [&](std::uint32_t i) {
    return std::pair{std::min(nx - 1, static_cast<int>((p(i, 0) - lo[0]) / c)),
                     std::min(ny - 1, static_cast<int>((p(i, 1) - lo[1]) / c))};
  };
  std::vector<std::uint32_t> start(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) + 1, 0);
  for (const auto i : wall) {
    const auto [cx, cy] = cell_of(i);
    ++start[static_cast<std::size_t>(cx) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(cy) + 1];
  }
  for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
  std::vector<std::uint32_t> binned(wall.size());
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (const auto i : wall) {
      const auto [cx, cy] = cell_of(i);
      binned[fill[static_cast<std::size_t>(cx) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(cy)]++] = i;
    }
  }
  const double m2 = o.floor_margin_mm * o.floor_margin_mm;
  std::vector<std::uint32_t> rim;  // layer points under a foot wall
  for (const auto i : layer) {
    const auto [cx, cy] = cell_of(i);
    bool under_wall = false;
    for (int ax = std::max(0, cx - 1); ax <= std::min(nx - 1, cx + 1) && !under_wall; ++ax)
      for (int ay = std::max(0, cy - 1); ay <= std::min(ny - 1, cy + 1) && !under_wall; ++ay) {
        const std::size_t b = static_cast<std::size_t>(ax) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(ay);
        for (std::uint32_t k = start[b]; k < start[b + 1] && !under_wall; ++k) {
          const auto j = binned[k];
          const double dx = p(j, 0) - p(i, 0), dy = p(j, 1) - p(i, 1);
          under_wall = dx * dx + dy * dy <= m2;
        }
      }
    (under_wall ? rim : res.floor).push_back(i);
  }
  if (res.floor.size() < o.floor_min_points) {
    res.floor.clear();
    return res;
  }
  // Wider than the feet: the layer's robust extent exceeds the walls' on some axis.
  auto extent = [&](const std::vector<std::uint32_t>& set, int a) {
    std::vector<double> v;
    v.reserve(set.size());
    for (const auto i : set) v.push_back(p(i, a));
    return quantile(v, 0.98) - quantile(v, 0.02);
  };
  const bool wider = extent(res.floor, 0) > extent(wall, 0) + 2 * h || extent(res.floor, 1) > extent(wall, 1) + 2 * h;
  if (!wider) {
    res.floor.clear();
    return res;
  }
  res.found = true;
  res.z = zf;
  return res;
}

}  // namespace

const char* to_string(PointFate fate) {
  switch (fate) {
    case PointFate::kept: return "kept";
    case PointFate::outlier: return "outlier";
    case PointFate::floor: return "floor";
    case PointFate::isolated: return "isolated";
    case PointFate::cluster: return "cluster";
  }
  return "?";
}

std::string FilterNoiseResult::brief_report() const {
  const double n = std::max<double>(1, static_cast<double>(input_points));
  auto pct = [&](std::size_t c) { return 100.0 * static_cast<double>(c) / n; };
  const std::string floor_text =
      has_floor ? fmt::format("floor at z = {:.1f} mm: {} ({:.2f}%)", floor_z_mm, removed_floor, pct(removed_floor))
                : std::string("no floor");
  return fmt::format(
      "filter_noise: kept {} of {} points ({:.2f}%) in {} part{}; removed {} outliers ({:.2f}%), "
      "{} isolated ({:.2f}%), {} in {} noise cluster{} ({:.2f}%), {}; spacing {:.2f} mm, near "
      "link {:.2f} mm, {:.1f}% near; {:.0f} ms",
      kept, input_points, pct(kept), body_parts, body_parts == 1 ? "" : "s", removed_outliers,
      pct(removed_outliers), removed_isolated, pct(removed_isolated), removed_clusters,
      noise_clusters, noise_clusters == 1 ? "" : "s", pct(removed_clusters), floor_text,
      spacing_mm, link_mm, 100 * near_share, 1000 * seconds);
}

FilterNoiseResult filter_noise(const Points& points, const FilterNoiseOptions& opts) {
  const auto t0 = Clock::now();
  validate(opts);
  if (!points.allFinite()) throw InvalidInputError("filter_noise: the scan has a non-finite coordinate");
  if (points.rows() >= static_cast<Eigen::Index>(kNone))
    throw InvalidInputError(fmt::format("filter_noise: {} points; at most {} are supported", points.rows(), kNone - 1));
  const auto n = static_cast<std::size_t>(points.rows());
  if (n < opts.min_points)
    throw InvalidInputError(fmt::format("filter_noise: {} points; a body scan needs at least {}",
                                        fmt::group_digits(n), fmt::group_digits(opts.min_points)));
  FilterNoiseResult res;
  res.input_points = n;
  res.fate.assign(n, PointFate::kept);

  // Coarse outliers: far outside the robust (0.5%-99.5%) box of a sample.
  std::vector<std::uint32_t> live;
  live.reserve(n);
  {
    const std::size_t step = std::max<std::size_t>(1, n / 50'000);
    double lo[3], hi[3];
    std::vector<double> v;
    v.reserve(n / step + 1);
    for (int a = 0; a < 3; ++a) {
      v.clear();
      for (std::size_t i = 0; i < n; i += step) v.push_back(points(static_cast<Eigen::Index>(i), a));
      lo[a] = quantile_inplace(v, 0.005) - opts.outlier_margin_mm;
      hi[a] = quantile_inplace(v, 0.995) + opts.outlier_margin_mm;
    }
    for (std::size_t i = 0; i < n; ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      const double x = points(r, 0), y = points(r, 1), z = points(r, 2);
      if (x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1] && z >= lo[2] && z <= hi[2])
        live.push_back(static_cast<std::uint32_t>(i));
      else
        res.fate[i] = PointFate::outlier;
    }
  }
  res.removed_outliers = n - live.size();

  // The floor patch goes before clustering: it touches the feet.
  if (opts.remove_floor) {
    const FloorResult fl = find_floor(points, live, opts);
    if (fl.found) {
      res.has_floor = true;
      res.floor_z_mm = fl.z;
      for (const auto i : fl.floor) res.fate[i] = PointFate::floor;
      res.removed_floor = fl.floor.size();
      live.erase(std::remove_if(live.begin(), live.end(), [&](std::uint32_t i) { return res.fate[i] != PointFate::kept; }),
                 live.end());
    }
  }

  // Wang, Chang & Yuen §4.1, the distance membership functions: a distance d is
  // "near" with membership 1 up to a = near_full_spacing * S, 0 ("far") from
  // b = near_zero_spacing * S and linear between, S being the scan's typical
  // k-NN distance; a link is near at membership >= 0.5, i.e. d <= L = (a + b) / 2.
  // S is estimated on a 1/16 subsample (k-NN distances there are 4 times longer on
  // a surface), then measured on the full grid.
  const int k = opts.neighbours;
  const double half = 0.5 * (opts.near_full_spacing + opts.near_zero_spacing);
  const double s_cap = opts.max_link_mm / half;  // spacing beyond which the link is capped
  const double thin = std::sqrt(static_cast<double>(kSubsample));
  double spacing = s_cap;
  {
    std::vector<std::uint32_t> sub;
    sub.reserve(live.size() / kSubsample + 1);
    for (std::size_t i = 0; i < live.size(); i += kSubsample) sub.push_back(live[i]);
    const Grid pilot = build_grid(points, sub, s_cap * thin);
    const double m = median_far_last(sample_kth(pilot, k, 1, 2000));
    if (std::isfinite(m)) spacing = std::min(s_cap, m / thin);
  }
  // The grid's cells must lie in [L / 2, L / sqrt(3)]: no larger, so that a cell's
  // points are pairwise near; no smaller, so that two cells reach L. Built for the
  // estimate, the grid fits a measured L up to 2 / sqrt(3) times longer (the
  // estimate runs a little short: range noise thickens the full-density surface);
  // otherwise it is rebuilt.
  double link = std::min(opts.max_link_mm, half * spacing);
  Grid g = build_grid(points, live, 0.99 * link / std::sqrt(3.0));
  std::vector<double> kth = sample_kth(g, k, 2, 1000);
  const double measured = median_far_last(kth);
  if (std::isfinite(measured)) {
    spacing = std::min(s_cap, measured);
    link = std::min(opts.max_link_mm, half * spacing);
  }
  if (g.cell > link / std::sqrt(3.0) || 2 * g.cell < link) {
    g = build_grid(points, live, link / std::sqrt(3.0) * (1 - 1e-6));
    // A box too large for the column cap gets coarser cells, and longer links.
    if (g.cell > link / std::sqrt(3.0)) link = g.cell * std::sqrt(3.0);
  }
  const double link_q = link / g.quantum;  // in the grid's quanta
  const auto r2 = static_cast<float>(link_q * link_q);
  const std::size_t nc = g.cells();
  {
    const double a_mm = opts.near_full_spacing * link / half, b_mm = opts.near_zero_spacing * link / half;
    std::size_t near = 0;
    for (const double d : kth) near += std::isfinite(d) && std::clamp((b_mm - d) / (b_mm - a_mm), 0.0, 1.0) >= 0.5;
    res.spacing_mm = spacing;
    res.near_share = kth.empty() ? 0 : static_cast<double>(near) / static_cast<double>(kth.size());
  }
  res.link_mm = link;

  // Rule 1: points joined by near links are clustered together.
  UnionFind uf(nc);
  link_cells(g, cell_boxes(g), r2, uf);

  // Rule 2: the largest cluster is the body.
  std::vector<std::uint32_t> size(nc), root(nc);
  for (std::uint32_t c = 0; c < nc; ++c) {
    root[c] = uf.find(c);
    size[root[c]] += g.cell_start[c + 1] - g.cell_start[c];
  }
  std::uint32_t body = kNone;
  for (std::uint32_t c = 0; c < nc; ++c)
    if (root[c] == c && (body == kNone || size[c] > size[body])) body = c;

  // Parts of the body cut off by a scan hole or thinly sampled: clusters near the
  // body (in cells of part_gap_mm / 2 next to a body cell) of some size; §4.1's
  // "near" at the level of sets.
  std::vector<std::uint8_t> keep_root(nc, 0);
  if (body != kNone) keep_root[body] = 1;
  if (body != kNone && opts.part_gap_mm > 0) {
    const std::size_t min_size = std::max<std::size_t>(1, opts.part_min_points);
    std::vector<std::uint8_t> is_candidate(nc, 0);
    bool any = false;
    for (std::uint32_t c = 0; c < nc; ++c)
      if (root[c] == c && c != body && size[c] >= min_size) {
        is_candidate[c] = 1;
        any = true;
      }
    if (any) {
      const double cc = std::max(opts.part_gap_mm / 2, g.cell);
      const int nx = static_cast<int>(g.nx * g.cell / cc) + 1, ny = static_cast<int>(g.ny * g.cell / cc) + 1,
                nz = static_cast<int>(g.nz * g.cell / cc) + 1;
      const double coarse_per_quantum = g.quantum / cc;
      auto coarse = [&](std::uint16_t v, int cells) {
        return std::min(cells - 1, static_cast<int>(v * coarse_per_quantum));
      };
      auto key = [&](int x, int y, int z) {
        return (static_cast<std::size_t>(x) * static_cast<std::size_t>(ny) + static_cast<std::size_t>(y)) *
                   static_cast<std::size_t>(nz) +
               static_cast<std::size_t>(z);
      };
      std::vector<bool> occupied(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) * static_cast<std::size_t>(nz),
                                 false);
      for (std::uint32_t c = 0; c < nc; ++c)
        if (root[c] == body) {
          const Rec& r = g.pts[g.cell_start[c]];
          occupied[key(coarse(r.x, nx), coarse(r.y, ny), coarse(r.z, nz))] = true;
        }
      for (std::uint32_t c = 0; c < nc; ++c) {
        const auto r = root[c];
        if (!is_candidate[r] || keep_root[r]) continue;
        const Rec& p = g.pts[g.cell_start[c]];
        const int x = coarse(p.x, nx), y = coarse(p.y, ny), z = coarse(p.z, nz);
        bool hit = false;
        for (int ax = std::max(0, x - 1); ax <= std::min(nx - 1, x + 1) && !hit; ++ax)
          for (int ay = std::max(0, y - 1); ay <= std::min(ny - 1, y + 1) && !hit; ++ay)
            for (int az = std::max(0, z - 1); az <= std::min(nz - 1, z + 1) && !hit; ++az) hit = occupied[key(ax, ay, az)];
        if (hit) keep_root[r] = 1;
      }
    }
  }

  // Fates per cell, then per point: only points in columns holding a removed cell
  // need their cell looked up.
  std::vector<std::uint8_t> counted(nc, 0);
  std::vector<PointFate> cell_fate(nc, PointFate::kept);
  std::vector<bool> column_has_removed(g.col_cell_start.size(), false);
  res.body_parts = 0;
  for (int cx = 0; cx < g.nx; ++cx)
    for (int cy = 0; cy < g.ny; ++cy) {
      const std::size_t col = g.column(cx, cy);
      for (std::uint32_t c = g.col_cell_start[col]; c < g.col_cell_start[col + 1]; ++c) {
        const auto r = root[c];
        const bool keep = keep_root[r];
        if (!counted[r]) {
          counted[r] = 1;
          if (keep)
            ++res.body_parts;
          else if (size[r] >= kClusterReportMin)
            ++res.noise_clusters;
        }
        if (keep) continue;
        cell_fate[c] = size[r] >= kClusterReportMin ? PointFate::cluster : PointFate::isolated;
        column_has_removed[col] = true;
      }
    }
  for (const auto i : live) {
    const Rec r = g.quantise(points, i);
    if (!column_has_removed[g.column(g.ix(r), g.iy(r))]) continue;
    const std::uint32_t c = g.find_cell(r);
    SARTOR_ASSERT(c != kNone, "a point outside the grid it was sorted into");
    const PointFate f = cell_fate[c];
    if (f == PointFate::kept) continue;
    res.fate[i] = f;
    ++(f == PointFate::cluster ? res.removed_clusters : res.removed_isolated);
  }

  res.kept = n - res.removed_outliers - res.removed_floor - res.removed_isolated - res.removed_clusters;
  if (res.kept < opts.min_points)
    throw InvalidInputError(fmt::format("filter_noise: {} points after noise filtering (of {}); a body scan needs at least {}",
                                        fmt::group_digits(res.kept), fmt::group_digits(n),
                                        fmt::group_digits(opts.min_points)));
  res.points.resize(static_cast<Eigen::Index>(res.kept), 3);
  Eigen::Index row = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (res.fate[i] == PointFate::kept) res.points.row(row++) = points.row(static_cast<Eigen::Index>(i));
  res.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return res;
}

}  // namespace sartor::modeling
