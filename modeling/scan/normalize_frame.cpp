#include "modeling/scan/normalize_frame.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "modeling/core/errors.h"

namespace sartor::modeling {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::array<LengthUnit, 4> kUnits{LengthUnit::mm, LengthUnit::cm, LengthUnit::m, LengthUnit::in};
// Coarse body: voxels of 1/48 of the largest robust extent.
constexpr double kVoxelsAlongExtent = 48;
// End footprints: slabs from 2% to 6% of the height in from each end, on a grid
// of 1/60 of the height; a part holds at least 10% of its slab's points.
constexpr double kSlabFrom = 0.02, kSlabTo = 0.06, kFootprintCells = 60, kPartShare = 0.10;
// Inner slabs from 18% to 22% of the height in from each end (shoulders or
// calves) and the weight of the log of their areas' ratio in the end score.
constexpr double kInFrom = 0.18, kInTo = 0.22, kInWeight = 1.0;
// Estimation works on an even sample of at most this many points.
constexpr std::size_t kSample = 100'000;

void validate(const NormalizeOptions& o) {
  auto check = [](bool ok, const char* what) {
    if (!ok) throw InvalidInputError(std::string("Violated constraint: NormalizeOptions::") + what);
  };
  check(o.up_sign >= -1 && o.up_sign <= 1, "up_sign in {-1, 0, 1}");
  check(std::isfinite(o.min_height_mm) && o.min_height_mm > 0, "min_height_mm > 0");
  check(std::isfinite(o.max_height_mm) && o.max_height_mm > o.min_height_mm, "max_height_mm > min_height_mm");
  check(std::isfinite(o.min_elongation) && o.min_elongation >= 1, "min_elongation >= 1");
  check(std::isfinite(o.min_end_score) && o.min_end_score >= 0, "min_end_score >= 0");
  check(std::isfinite(o.sole_quantile) && o.sole_quantile >= 0 && o.sole_quantile < 0.5, "sole_quantile in [0, 0.5)");
}

double quantile_inplace(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

// "30.0 m", "1.7 m", "850 mm", "30.0 km".
std::string format_length(double mm) {
  if (mm >= 1e6) return fmt::format("{:.1f} km", mm / 1e6);
  if (mm >= 1000) return fmt::format("{:.1f} m", mm / 1000);
  if (mm >= 1) return fmt::format("{:.0f} mm", mm);
  return fmt::format("{:.3g} mm", mm);
}

// The points of the largest dense connected set of coarse voxels: the body with
// its floor, without stray points and noise clusters. Returns row indices (a
// scan has fewer than 2^32 points: read_scan caps it far lower).
std::vector<std::uint32_t> coarse_body(const Points& p) {
  const Eigen::Index n = p.rows();
  const Eigen::Index step = std::max<Eigen::Index>(1, n / static_cast<Eigen::Index>(kSample));
  double lo[3], hi[3];
  std::vector<double> v;
  for (int a = 0; a < 3; ++a) {
    v.clear();
    for (Eigen::Index i = 0; i < n; i += step) v.push_back(p(i, a));
    lo[a] = quantile_inplace(v, 0.01);
    hi[a] = quantile_inplace(v, 0.99);
  }
  const double ext = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  std::vector<std::uint32_t> all;
  if (!(ext > 0)) {  // degenerate: every point alike
    all.resize(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) all[static_cast<std::size_t>(i)] = static_cast<std::uint32_t>(i);
    return all;
  }
  const double vox = ext / kVoxelsAlongExtent;
  int dim[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] -= 0.25 * ext;
    hi[a] += 0.25 * ext;
    dim[a] = static_cast<int>((hi[a] - lo[a]) / vox) + 1;
  }
  const std::size_t cells = static_cast<std::size_t>(dim[0]) * static_cast<std::size_t>(dim[1]) * static_cast<std::size_t>(dim[2]);
  // Voxel of point i, or cells when outside the grid.
  auto voxel = [&](Eigen::Index i) {
    std::size_t k = 0;
    for (int a = 0; a < 3; ++a) {
      const double t = (p(i, a) - lo[a]) / vox;
      if (!(t >= 0 && t < dim[a])) return cells;
      k = k * static_cast<std::size_t>(dim[a]) + static_cast<std::size_t>(t);
    }
    return k;
  };
  std::vector<std::uint32_t> count(cells, 0);
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::size_t k = voxel(i);
    if (k < cells) ++count[k];
  }
  std::vector<double> occupied;
  for (const auto c : count)
    if (c > 0) occupied.push_back(c);
  const double dense = std::max(3.0, 0.02 * quantile_inplace(occupied, 0.9));
  // Largest 26-connected set of dense voxels, by points.
  std::vector<std::int32_t> label(cells, -1);
  std::vector<std::size_t> stack;
  std::size_t best_points = 0;
  std::int32_t best = -1, next = 0;
  for (std::size_t s = 0; s < cells; ++s) {
    if (count[s] < dense || label[s] >= 0) continue;
    std::size_t pts = 0;
    label[s] = next;
    stack.assign(1, s);
    while (!stack.empty()) {
      const std::size_t k = stack.back();
      stack.pop_back();
      pts += count[k];
      const int z = static_cast<int>(k % static_cast<std::size_t>(dim[2]));
      const int y = static_cast<int>((k / static_cast<std::size_t>(dim[2])) % static_cast<std::size_t>(dim[1]));
      const int x = static_cast<int>(k / (static_cast<std::size_t>(dim[2]) * static_cast<std::size_t>(dim[1])));
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            const int ax = x + dx, ay = y + dy, az = z + dz;
            if (ax < 0 || ay < 0 || az < 0 || ax >= dim[0] || ay >= dim[1] || az >= dim[2]) continue;
            const auto nb = (static_cast<std::size_t>(ax) * static_cast<std::size_t>(dim[1]) + static_cast<std::size_t>(ay)) *
                                static_cast<std::size_t>(dim[2]) +
                            static_cast<std::size_t>(az);
            if (count[nb] < dense || label[nb] >= 0) continue;
            label[nb] = next;
            stack.push_back(nb);
          }
    }
    if (pts > best_points) {
      best_points = pts;
      best = next;
    }
    ++next;
  }
  std::vector<std::uint32_t> body;
  body.reserve(best_points);
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::size_t k = voxel(i);
    if (k < cells && label[k] == best) body.push_back(static_cast<std::uint32_t>(i));
  }
  return body;
}

// Footprint of the points whose coordinate along `axis` lies in [from, to]:
// parts (8-connected groups of occupied cells holding kPartShare of the slab's
// points) and area (occupied cells, file units^2).
struct Footprint {
  int parts = 0;
  double area = 0;
};
Footprint footprint(const Points& p, const std::vector<std::uint32_t>& rows, int axis, double from, double to,
                    double cell) {
  const int u = (axis + 1) % 3, w = (axis + 2) % 3;
  std::vector<std::uint32_t> in;
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (const auto i : rows) {
    const double t = p(i, axis);
    if (t < from || t > to) continue;
    in.push_back(i);
    lo[0] = std::min(lo[0], p(i, u));
    hi[0] = std::max(hi[0], p(i, u));
    lo[1] = std::min(lo[1], p(i, w));
    hi[1] = std::max(hi[1], p(i, w));
  }
  Footprint f;
  if (in.size() < 10 || !(cell > 0)) return f;
  const int nu = std::min(4096, static_cast<int>((hi[0] - lo[0]) / cell) + 1);
  const int nw = std::min(4096, static_cast<int>((hi[1] - lo[1]) / cell) + 1);
  std::vector<std::uint32_t> count(static_cast<std::size_t>(nu) * static_cast<std::size_t>(nw), 0);
  auto at = [&](Eigen::Index i) {
    const int a = std::min(nu - 1, static_cast<int>((p(i, u) - lo[0]) / cell));
    const int b = std::min(nw - 1, static_cast<int>((p(i, w) - lo[1]) / cell));
    return static_cast<std::size_t>(a) * static_cast<std::size_t>(nw) + static_cast<std::size_t>(b);
  };
  for (const auto i : in) ++count[at(i)];
  std::vector<std::int32_t> label(count.size(), -1);
  std::vector<std::size_t> stack;
  const auto min_part = static_cast<std::size_t>(kPartShare * static_cast<double>(in.size()));
  std::size_t occupied = 0;
  std::int32_t next = 0;
  for (std::size_t s = 0; s < count.size(); ++s) {
    if (count[s] == 0) continue;
    ++occupied;
    if (label[s] >= 0) continue;
    std::size_t pts = 0;
    label[s] = next;
    stack.assign(1, s);
    while (!stack.empty()) {
      const std::size_t k = stack.back();
      stack.pop_back();
      pts += count[k];
      const int a = static_cast<int>(k / static_cast<std::size_t>(nw)), b = static_cast<int>(k % static_cast<std::size_t>(nw));
      for (int da = -1; da <= 1; ++da)
        for (int db = -1; db <= 1; ++db) {
          const int x = a + da, y = b + db;
          if (x < 0 || y < 0 || x >= nu || y >= nw) continue;
          const std::size_t nb = static_cast<std::size_t>(x) * static_cast<std::size_t>(nw) + static_cast<std::size_t>(y);
          if (count[nb] == 0 || label[nb] >= 0) continue;
          label[nb] = next;
          stack.push_back(nb);
        }
    }
    if (pts >= min_part) ++f.parts;
    ++next;
  }
  f.area = static_cast<double>(occupied) * cell * cell;
  return f;
}

// The proper rotation taking +axis (times sign) to +z: its rows are the new x, y
// and z axes in the file's coordinates (x' = the next axis cyclically, y' = z' x x').
Eigen::Matrix3d up_rotation(int axis, int sign) {
  const Vec3 zn = sign * Vec3::Unit(axis);
  const Vec3 xn = Vec3::Unit((axis + 1) % 3);
  const Vec3 yn = zn.cross(xn);
  Eigen::Matrix3d r;
  r.row(0) = xn.transpose();
  r.row(1) = yn.transpose();
  r.row(2) = zn.transpose();
  return r;
}

}  // namespace

const char* to_string(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::automatic: return "auto";
    case LengthUnit::mm: return "mm";
    case LengthUnit::cm: return "cm";
    case LengthUnit::m: return "m";
    case LengthUnit::in: return "in";
  }
  return "?";
}

const char* to_string(UpAxis axis) {
  switch (axis) {
    case UpAxis::automatic: return "auto";
    case UpAxis::x: return "x";
    case UpAxis::y: return "y";
    case UpAxis::z: return "z";
  }
  return "?";
}

LengthUnit parse_length_unit(const std::string& text) {
  if (text == "auto") return LengthUnit::automatic;
  if (text == "mm") return LengthUnit::mm;
  if (text == "cm") return LengthUnit::cm;
  if (text == "m") return LengthUnit::m;
  if (text == "in" || text == "inch") return LengthUnit::in;
  throw InvalidInputError(fmt::format("unknown length unit '{}'; expected auto, mm, cm, m or in", text));
}

UpAxis parse_up_axis(const std::string& text) {
  if (text == "auto") return UpAxis::automatic;
  if (text == "x") return UpAxis::x;
  if (text == "y") return UpAxis::y;
  if (text == "z") return UpAxis::z;
  throw InvalidInputError(fmt::format("unknown up axis '{}'; expected auto, x, y or z", text));
}

double millimetres_per(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::automatic: return 0;
    case LengthUnit::mm: return 1;
    case LengthUnit::cm: return 10;
    case LengthUnit::m: return 1000;
    case LengthUnit::in: return 25.4;
  }
  return 0;
}

std::string FrameResult::brief_report() const {
  static constexpr const char* kAxis = "xyz";
  return fmt::format(
      "normalize_frame: up {}{} ({}), unit {} ({}), height {:.0f} mm; extents {:.4g} x {:.4g} x {:.4g} "
      "(elongation {:.2f}), end score {:+.2f} (parts {}/{}, areas {:.3g}/{:.3g}, a fifth in {:.3g}/{:.3g}); {} body points; {:.0f} ms",
      up_sign > 0 ? "+" : "-", kAxis[up_axis], axis_detected ? (sign_detected ? "detected" : "axis detected, sign given")
                                                              : (sign_detected ? "axis given, sign detected" : "given"),
      to_string(unit), unit_detected ? "detected" : "given", height_mm, extents[0], extents[1], extents[2],
      elongation, end_score, end_parts[0], end_parts[1], end_areas[0], end_areas[1], inner_areas[0], inner_areas[1],
      body_points, 1000 * seconds);
}

FrameResult normalize_frame(const Points& raw, const NormalizeOptions& opts) {
  const auto t0 = Clock::now();
  validate(opts);
  const auto n = static_cast<std::size_t>(raw.rows());
  if (n < opts.min_points)
    throw InvalidInputError(fmt::format("normalize_frame: {} points; a body scan needs at least {}",
                                        fmt::group_digits(n), fmt::group_digits(opts.min_points)));
  if (!raw.allFinite()) throw InvalidInputError("normalize_frame: the scan has a non-finite coordinate");
  if (n >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidInputError(fmt::format("normalize_frame: {} points; at most {} are supported", n,
                                        std::numeric_limits<std::uint32_t>::max() - 1));
  FrameResult res;

  // A coarse body first (Wang, Chang & Yuen §4.1 does the fine filtering later):
  // stray points and noise clusters would stretch the extents.
  const std::vector<std::uint32_t> body = coarse_body(raw);
  res.body_points = body.size();
  if (body.size() < opts.min_points / 2)
    throw InvalidInputError(fmt::format("normalize_frame: only {} of {} points form a dense connected body; "
                                        "is this a body scan?",
                                        fmt::group_digits(body.size()), fmt::group_digits(n)));
  const std::size_t step = std::max<std::size_t>(1, body.size() / kSample);
  std::vector<std::uint32_t> sample;
  for (std::size_t k = 0; k < body.size(); k += step) sample.push_back(body[k]);
  std::array<double, 3> lo{}, hi{};
  std::vector<double> v;
  for (int a = 0; a < 3; ++a) {
    v.clear();
    for (const auto i : sample) v.push_back(raw(i, a));
    lo[static_cast<std::size_t>(a)] = quantile_inplace(v, 0.0005);
    hi[static_cast<std::size_t>(a)] = quantile_inplace(v, 0.9995);
    res.extents[static_cast<std::size_t>(a)] = hi[static_cast<std::size_t>(a)] - lo[static_cast<std::size_t>(a)];
  }

  // The up axis: the body's longest extent.
  std::array<int, 3> by_extent{0, 1, 2};
  std::sort(by_extent.begin(), by_extent.end(),
            [&](int a, int b) { return res.extents[static_cast<std::size_t>(a)] > res.extents[static_cast<std::size_t>(b)]; });
  const double longest = res.extents[static_cast<std::size_t>(by_extent[0])];
  const double second = res.extents[static_cast<std::size_t>(by_extent[1])];
  if (!(longest > 0))
    throw InvalidInputError("normalize_frame: the body's points all coincide; is this a body scan?");
  res.elongation = second > 0 ? longest / second : std::numeric_limits<double>::infinity();
  if (opts.up_axis == UpAxis::automatic) {
    if (!(res.elongation >= opts.min_elongation))
      throw InvalidInputError(fmt::format(
          "normalize_frame: no clear up axis: the scan's extents are {:.4g} x {:.4g} x {:.4g} (file units), its "
          "longest only {:.2f} times the next (a standing body's height is at least {:.2f} times its width); "
          "is this a body scan? (NormalizeOptions::up_axis gives the axis)",
          res.extents[0], res.extents[1], res.extents[2], res.elongation, opts.min_elongation));
    res.up_axis = by_extent[0];
    res.axis_detected = true;
  } else {
    res.up_axis = static_cast<int>(opts.up_axis) - 1;
  }
  const int axis = res.up_axis;
  const auto ua = static_cast<std::size_t>(axis);
  const double height_raw = hi[ua] - lo[ua];

  // Which end is up: the feet make a wider footprint than the head, often in two
  // parts; the head a single small one.
  {
    const double cell = height_raw / kFootprintCells;
    const Footprint low = footprint(raw, sample, axis, lo[ua] + kSlabFrom * height_raw, lo[ua] + kSlabTo * height_raw, cell);
    const Footprint high = footprint(raw, sample, axis, hi[ua] - kSlabTo * height_raw, hi[ua] - kSlabFrom * height_raw, cell);
    res.end_parts = {low.parts, high.parts};
    res.end_areas = {low.area, high.area};
    const double ratio = (low.area > 0 && high.area > 0) ? std::log(low.area / high.area) : 0;
    // And a fifth of the height in from the head is the shoulders' span, from the
    // feet the two calves: this tells the ends apart when a hole takes a foot
    // away and the two footprints are of one part and alike in area.
    const Footprint low_in = footprint(raw, sample, axis, lo[ua] + kInFrom * height_raw, lo[ua] + kInTo * height_raw, cell);
    const Footprint high_in = footprint(raw, sample, axis, hi[ua] - kInTo * height_raw, hi[ua] - kInFrom * height_raw, cell);
    res.inner_areas = {low_in.area, high_in.area};
    const double inner = (low_in.area > 0 && high_in.area > 0) ? std::log(high_in.area / low_in.area) : 0;
    res.end_score = ratio + 0.7 * ((low.parts >= 2 ? 1 : 0) - (high.parts >= 2 ? 1 : 0)) + kInWeight * inner;
  }
  if (opts.up_sign == 0) {
    if (!(std::abs(res.end_score) >= opts.min_end_score))
      throw InvalidInputError(fmt::format(
          "normalize_frame: cannot tell the head end from the feet end along {}: footprints of {} and {} "
          "part(s), areas {:.4g} and {:.4g} (file units^2), a fifth in {:.4g} and {:.4g}, score {:+.2f}; "
          "is this a body scan? (NormalizeOptions::up_sign gives the direction)",
          "xyz"[ua], res.end_parts[0], res.end_parts[1], res.end_areas[0], res.end_areas[1], res.inner_areas[0],
          res.inner_areas[1], res.end_score));
    res.up_sign = res.end_score > 0 ? 1 : -1;
    res.sign_detected = true;
  } else {
    res.up_sign = opts.up_sign;
  }

  // The unit: the one in which the height is plausible.
  const auto plausible = [&](double mm) { return mm >= opts.min_height_mm && mm <= opts.max_height_mm; };
  if (opts.unit == LengthUnit::automatic) {
    std::vector<LengthUnit> fits;
    for (const auto u : kUnits)
      if (plausible(height_raw * millimetres_per(u))) fits.push_back(u);
    if (fits.empty())
      throw InvalidInputError(fmt::format(
          "normalize_frame: height {} is implausible in every unit (mm, cm, m, in): {:.4g} file units read as "
          "{} (mm), {} (cm), {} (m) or {} (in); a standing body is {}-{} tall (NormalizeOptions::unit gives "
          "the unit)",
          format_length(height_raw), height_raw, format_length(height_raw), format_length(10 * height_raw),
          format_length(1000 * height_raw), format_length(25.4 * height_raw), format_length(opts.min_height_mm),
          format_length(opts.max_height_mm)));
    if (fits.size() > 1)
      throw InvalidInputError(fmt::format(
          "normalize_frame: height {:.4g} file units is plausible in both {} and {}; give the unit "
          "(NormalizeOptions::unit)",
          height_raw, to_string(fits[0]), to_string(fits[1])));
    res.unit = fits[0];
    res.unit_detected = true;
  } else {
    res.unit = opts.unit;
    if (!plausible(height_raw * millimetres_per(res.unit)))
      throw InvalidInputError(fmt::format("normalize_frame: height {} (read in {}) is implausible; a standing "
                                          "body is {}-{} tall",
                                          format_length(height_raw * millimetres_per(res.unit)), to_string(res.unit),
                                          format_length(opts.min_height_mm), format_length(opts.max_height_mm)));
  }
  res.scale = millimetres_per(res.unit);

  // Rotate and scale; soles at z = 0 at a low quantile of the coarse body.
  res.rotation = up_rotation(axis, res.up_sign);
  const Eigen::Matrix3d m = res.scale * res.rotation;
  // On all points of the coarse body: the soles are seen thinly (the lowest rim of
  // the feet), so only a few dozen points lie within millimetres of them. The
  // sample's 1% quantiles bound the candidates.
  const double sign = res.up_sign;
  v.clear();
  for (const auto i : sample) v.push_back(sign * raw(i, axis));
  const double low_cut = quantile_inplace(v, 0.01), high_cut = quantile_inplace(v, 0.99);
  std::vector<double> low, high;
  for (const auto i : body) {
    const double t = sign * raw(i, axis);
    if (t <= low_cut) low.push_back(t);
    if (t >= high_cut) high.push_back(-t);
  }
  const auto rank = static_cast<double>(body.size()) * opts.sole_quantile;
  auto kth_of = [&](std::vector<double>& w) {
    return w.empty() ? 0.0 : quantile_inplace(w, std::min(1.0, rank / static_cast<double>(w.size())));
  };
  const double sole = res.scale * kth_of(low), crown = -res.scale * kth_of(high);
  res.offset = Vec3(0, 0, -sole);
  res.height_mm = crown - sole;
  res.points.resize(raw.rows(), 3);
  for (Eigen::Index i = 0; i < raw.rows(); ++i) res.points.row(i) = (m * raw.row(i).transpose() + res.offset).transpose();
  res.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return res;
}

}  // namespace sartor::modeling
