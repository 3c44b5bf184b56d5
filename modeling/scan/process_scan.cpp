#include "modeling/scan/process_scan.h"

#include <chrono>

#include <fmt/format.h>

#include "modeling/body/build_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/scan/fit_body.h"

namespace sartor::modeling {

nlohmann::json ScanReport::to_json() const {
  nlohmann::json j;
  j["input_points"] = input_points;
  j["kept_points"] = kept_points;
  j["removed"] = {{"outliers", removed_outliers}, {"floor", removed_floor},
                  {"isolated", removed_isolated}, {"clusters", removed_clusters}};
  j["unit"] = unit;
  j["unit_detected"] = unit_detected;
  j["up_axis"] = std::string(1, "xyz"[up_axis]);
  j["up_detected"] = up_detected;
  j["yaw_deg"] = yaw_deg;
  j["facing_deg"] = facing_deg;
  auto& lm = j["landmarks"] = nlohmann::json::array();
  for (const auto& l : landmarks)
    lm.push_back({{"name", l.name}, {"value_mm", l.value_mm}, {"fell_back", l.fell_back}, {"rule", l.rule}});
  auto& sec = j["sections"] = nlohmann::json::array();
  for (const auto& s : sections)
    sec.push_back({{"name", s.name}, {"samples", s.samples}, {"holes", s.holes},
                   {"rms_mm", s.rms_mm}, {"max_mm", s.max_mm}});
  auto& ext = j["extremal_girths"] = nlohmann::json::array();
  for (const auto& g : extremal_girths)
    ext.push_back({{"name", g.name}, {"value_mm", g.value_mm}, {"level_mm", g.level_mm}, {"range", g.range}});
  j["seconds"] = seconds;
  return j;
}

std::string ScanReport::brief_report() const {
  int fallbacks = 0;
  for (const auto& l : landmarks) fallbacks += l.fell_back;
  double worst = 0;
  for (const auto& s : sections) worst = std::max(worst, s.rms_mm);
  return fmt::format("{} of {} points kept, unit {}{}, facing {:.1f} deg, {} landmarks "
                     "({} by default), worst section RMS {:.2f} mm, {:.2f} s",
                     kept_points, input_points, unit, unit_detected ? " (detected)" : "",
                     facing_deg, landmarks.size(), fallbacks, worst, seconds);
}

ScanResult process_scan(const Points& raw, const ScanOptions& opts, const std::string& source) {
  const auto t0 = std::chrono::steady_clock::now();
  ScanResult out;
  auto& rep = out.report;
  rep.input_points = std::size_t(raw.rows());
  try {
    const FrameResult frame = normalize_frame(raw, opts.frame);
    rep.unit = to_string(frame.unit);
    rep.unit_detected = frame.unit_detected;
    rep.up_axis = frame.up_axis;
    rep.up_detected = frame.axis_detected;
    const FilterNoiseResult clean = filter_noise(frame.points, opts.noise);
    rep.kept_points = clean.kept;
    rep.removed_outliers = clean.removed_outliers;
    rep.removed_floor = clean.removed_floor;
    rep.removed_isolated = clean.removed_isolated;
    rep.removed_clusters = clean.removed_clusters;
    // Noise clusters are small; a removed part a quarter the size of the body
    // is another person (or a large object) in the booth.
    if (clean.removed_clusters > clean.kept / 4)
      throw InvalidInputError(fmt::format(
          "a second body ({} points beside the {} kept) stands apart from this one: one person per scan",
          clean.removed_clusters, clean.kept));
    // orient's slice counts are for a dense scan; a sparser one's slices of
    // the same thickness hold proportionally fewer points (a 40,000-point
    // scan's ankle slice about 160, a 20,000-point one's 70-95, refused at
    // 200), down to a floor of 40.
    OrientOptions orientation = opts.orientation;
    if (clean.kept < kDenseScanPoints)
      orientation.min_slice_points = std::max<std::size_t>(
          std::min<std::size_t>(40, orientation.min_slice_points),
          orientation.min_slice_points * clean.kept / kDenseScanPoints);
    const OrientResult o = orient(clean.points, orientation);
    rep.yaw_deg = o.yaw_deg;
    rep.facing_deg = o.facing_deg;
    const CloudMeasures cm = measure_cloud(o.points);
    rep.landmarks = cm.landmarks;
    rep.extremal_girths = cm.extremal;
    out.model = fit_feature_model(o.points, cm, &rep.sections);
    out.measured = measure(out.model);
    out.model.landmarks = out.measured.landmarks;
    out.mesh = build_mesh(out.model);
  } catch (const InvalidInputError& e) {
    throw InvalidInputError(source + ": " + e.what());
  } catch (const SolverError& e) {
    throw SolverError(source + ": " + e.what());
  }
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace sartor::modeling
