// Garment benchmark: for synthetic bodies of both sexes, every garment type
// (bodice, skirt, dress) with the default ease: garment girth against body girth
// plus ease at bust, waist and hip, the length difference of every sewn seam in
// 2D, the flattening strain and area change of every piece, and the time per
// garment (body synthesis not included).
//
//   build/tests/bench_garment [--per-sex N] [--seed S] [--verbose]
#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <vector>

#include "modeling/garment/make_garment.h"
#include "modeling/synth/population.h"
#include "modeling/synth/synthesize_body.h"

using namespace sartor::modeling;

namespace {
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}
}  // namespace

int main(int argc, char** argv) {
  int per_sex = 5;
  unsigned seed = 3;
  bool verbose = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--per-sex") && i + 1 < argc)
      per_sex = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc)
      seed = unsigned(std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--verbose"))
      verbose = true;
  }
  std::vector<double> girth_err, seam_err, rms, maxs, area, secs, cpu;
  int garments = 0, failed = 0, pieces_over = 0, pieces = 0;
  std::vector<std::pair<std::string, std::array<double, 3>>> piece_strain;
  std::map<std::string, int> darts;  // per piece name, summed over garments
  for (Sex sex : {Sex::female, Sex::male}) {
    const auto people = sample_people(builtin_population(), sex, per_sex, seed);
    for (std::size_t i = 0; i < people.size(); ++i) {
      const SynthesisResult body = synthesize_body(people[i]);
      for (GarmentType type : {GarmentType::bodice, GarmentType::skirt, GarmentType::dress}) {
        try {
          const std::clock_t c0 = std::clock();
          const Garment g = make_garment(body.model, {.type = type});
          cpu.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
          ++garments;
          secs.push_back(g.seconds);
          for (const auto& c : g.girths) girth_err.push_back(std::abs(c.garment - c.body - c.ease));
          for (const auto& s : g.seams) seam_err.push_back(std::abs(s.length_a - s.length_b));
          for (const auto& p : g.pieces) {
            // Recomputed here, edge by edge, from the piece's 3D mesh and its pattern.
            const FlattenStrain st = flatten_strain(p.mesh, p.flat);
            rms.push_back(st.rms), maxs.push_back(st.max), area.push_back(st.area_change);
            ++pieces;
            piece_strain.push_back({p.name, {st.rms, st.max, st.area_change}});
            darts[p.name] += int(p.darts.size());
            if (st.rms > 0.01 || st.max > 0.03 || st.area_change > 0.01) ++pieces_over;
          }
          if (verbose)
            fmt::print("{} {} {}\n{}", sex == Sex::female ? "female" : "male", i, to_string(type),
                       g.brief_report());
        } catch (const std::exception& e) {
          ++failed;
          fmt::print("{} {} {}: failed: {}\n", sex == Sex::female ? "female" : "male", i,
                     to_string(type), e.what());
        }
      }
    }
  }
  fmt::print("garments: {} made, {} failed\n", garments, failed);
  fmt::print("girth |garment - (body + ease)|: median {:.3f} mm, max {:.3f} mm\n",
             quantile(girth_err, 0.5),
             girth_err.empty() ? NAN : *std::max_element(girth_err.begin(), girth_err.end()));
  fmt::print(
      "sewn seams |length a - length b| in 2D: median {:.3f} mm, p95 {:.3f} mm, max {:.3f} mm ({} "
      "seams)\n",
      quantile(seam_err, 0.5), quantile(seam_err, 0.95),
      seam_err.empty() ? NAN : *std::max_element(seam_err.begin(), seam_err.end()),
      seam_err.size());
  fmt::print("sewn seams within 1 mm: {} of {}; girths within 2 mm: {} of {}\n",
             std::count_if(seam_err.begin(), seam_err.end(), [](double e) { return e <= 1.0; }),
             seam_err.size(),
             std::count_if(girth_err.begin(), girth_err.end(), [](double e) { return e <= 2.0; }),
             girth_err.size());
  fmt::print("strain RMS per piece: median {:.2f}%, max {:.2f}%\n", 100 * quantile(rms, 0.5),
             rms.empty() ? NAN : 100 * *std::max_element(rms.begin(), rms.end()));
  fmt::print("strain max per piece: median {:.2f}%, max {:.2f}%\n", 100 * quantile(maxs, 0.5),
             maxs.empty() ? NAN : 100 * *std::max_element(maxs.begin(), maxs.end()));
  fmt::print("area change per piece: median {:.2f}%, max {:.2f}%\n", 100 * quantile(area, 0.5),
             area.empty() ? NAN : 100 * *std::max_element(area.begin(), area.end()));
  fmt::print("pieces over a limit (rms 1%, max 3%, area 1%): {} of {}\n", pieces_over, pieces);
  fmt::print(
      "time per garment: median {:.3f} s, max {:.3f} s wall; median {:.3f} s, max {:.3f} s CPU\n",
      quantile(secs, 0.5), secs.empty() ? NAN : *std::max_element(secs.begin(), secs.end()),
      quantile(cpu, 0.5), cpu.empty() ? NAN : *std::max_element(cpu.begin(), cpu.end()));
  fmt::print("garments within 2 s: {} of {} wall, {} of {} CPU\n",
             std::count_if(secs.begin(), secs.end(), [](double t) { return t <= 2.0; }),
             secs.size(), std::count_if(cpu.begin(), cpu.end(), [](double t) { return t <= 2.0; }),
             cpu.size());
  // Per type and piece: how often each target is met.
  std::map<std::string, std::array<int, 4>> per_piece;  // pieces, rms ok, max ok, area ok
  for (const auto& [name, s] : piece_strain) {
    auto& c = per_piece[name];
    ++c[0];
    c[1] += s[0] <= 0.01, c[2] += s[1] <= 0.03, c[3] += s[2] <= 0.01;
  }
  for (const auto& [name, c] : per_piece)
    fmt::print(
        "  {:<16} rms<=1%: {:>3}/{:<3} max<=3%: {:>3}/{:<3} area<=1%: {:>3}/{:<3} darts: {:.1f} "
        "a piece\n",
        name, c[1], c[0], c[2], c[0], c[3], c[0], double(darts[name]) / c[0]);
  return failed ? 1 : 0;
}
