// Garment benchmark: for synthetic bodies of both sexes, every garment type
// (bodice, skirt, dress) with the default ease: garment girth against body girth
// plus ease at bust, waist and hip, the length difference of every sewn seam in
// 2D, the flattening strain and area change of every piece, and the time per
// garment (body synthesis not included). --seeds runs several samples of bodies
// in one go; --clearance also counts the garment's vertices (every third) that
// lie inside the body's mesh (generalized winding number over its triangles);
// --clearance-pieces counts them piece by piece on the bodices (every third
// vertex of each piece's mesh).
//
//   build/tests/bench_garment [--per-sex N] [--seed S | --seeds S1,S2,...] [--clearance]
//                             [--clearance-pieces] [--verbose]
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

#include "modeling/body/build_mesh.h"
#include "modeling/body/check_mesh.h"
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
// How many of `cloth`'s vertices (every `step`-th) lie inside the closed mesh
// `body` (|generalized winding number| > 1/2), and how many were looked at.
std::pair<int, int> count_inside(const TriMesh& body, const Points& cloth, int step) {
  int inside = 0, total = 0;
  for (int v = 0; v < cloth.rows(); v += step, ++total)
    inside += std::abs(winding_number(body, cloth.row(v).transpose())) > 0.5;
  return {inside, total};
}
double share_inside(const TriMesh& body, const Points& cloth, int step) {
  const auto [inside, total] = count_inside(body, cloth, step);
  return total ? double(inside) / total : 0;
}
}  // namespace

int main(int argc, char** argv) {
  int per_sex = 5;
  unsigned first_seed = 3;
  bool verbose = false, clearance = false, clearance_pieces = false;
  std::vector<unsigned> seeds;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--per-sex") && i + 1 < argc)
      per_sex = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc)
      first_seed = unsigned(std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc)
      for (char* t = std::strtok(argv[++i], ","); t; t = std::strtok(nullptr, ","))
        seeds.push_back(unsigned(std::atoi(t)));
    else if (!std::strcmp(argv[i], "--verbose"))
      verbose = true;
    else if (!std::strcmp(argv[i], "--clearance"))
      clearance = true;
    else if (!std::strcmp(argv[i], "--clearance-pieces"))
      clearance = clearance_pieces = true;
  }
  if (seeds.empty()) seeds.push_back(first_seed);
  std::vector<double> inside;  // per bodice or dress: share of its vertices inside the body
  int folded_pieces = 0;
  std::vector<double> girth_err, seam_err, rms, maxs, area, secs, cpu;
  int garments = 0, failed = 0, pieces_over = 0, pieces = 0;
  std::vector<std::pair<std::string, std::array<double, 3>>> piece_strain;
  std::map<std::string, int> darts;                         // per piece name, summed over garments
  std::map<std::string, std::pair<int, int>> inside_piece;  // bodice pieces: inside, looked at
  for (unsigned seed : seeds)
    for (Sex sex : {Sex::female, Sex::male}) {
      const auto people = sample_people(builtin_population(), sex, per_sex, seed);
      for (std::size_t i = 0; i < people.size(); ++i) {
        const SynthesisResult body = synthesize_body(people[i]);
        const TriMesh body_mesh = clearance ? build_mesh(body.model) : TriMesh{};
        for (GarmentType type : {GarmentType::bodice, GarmentType::skirt, GarmentType::dress}) {
          try {
            const std::clock_t c0 = std::clock();
            const Garment g = make_garment(body.model, {.type = type});
            cpu.push_back(double(std::clock() - c0) / CLOCKS_PER_SEC);
            ++garments;
            secs.push_back(g.seconds);
            for (const auto& c : g.girths)
              girth_err.push_back(std::abs(c.garment - c.body - c.ease));
            for (const auto& s : g.seams) seam_err.push_back(std::abs(s.length_a - s.length_b));
            for (const auto& p : g.pieces) {
              // Recomputed here, edge by edge, from the piece's 3D mesh and its pattern.
              const FlattenStrain st = flatten_strain(p.mesh, p.flat);
              rms.push_back(st.rms), maxs.push_back(st.max), area.push_back(st.area_change);
              ++pieces;
              piece_strain.push_back({p.name, {st.rms, st.max, st.area_change}});
              darts[p.name] += int(p.darts.size());
              if (st.rms > 0.01 || st.max > 0.03 || st.area_change > 0.01) ++pieces_over;
              if (st.folded > 0) ++folded_pieces;
              if (st.folded > 0 && verbose)
                fmt::print("seed {} {} {} {}: {} has {} folded triangles\n", seed,
                           sex == Sex::female ? "female" : "male", i, to_string(type), p.name,
                           st.folded);
            }
            if (clearance && type != GarmentType::skirt)
              inside.push_back(share_inside(body_mesh, g.stitched.vertices, 3));
            if (clearance_pieces && type == GarmentType::bodice)
              for (const auto& p : g.pieces) {
                const auto [in, n] = count_inside(body_mesh, p.mesh.vertices, 3);
                inside_piece[p.name].first += in, inside_piece[p.name].second += n;
              }
            if (verbose)
              fmt::print("seed {} {} {} {}\n{}", seed, sex == Sex::female ? "female" : "male", i,
                         to_string(type), g.brief_report());
          } catch (const std::exception& e) {
            ++failed;
            fmt::print("seed {} {} {} {}: failed: {}\n", seed,
                       sex == Sex::female ? "female" : "male", i, to_string(type), e.what());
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
  fmt::print("pieces with folded triangles: {} of {}\n", folded_pieces, pieces);
  if (clearance)
    fmt::print("bodice vertices inside the body mesh: median {:.1f}%, max {:.1f}% ({} garments)\n",
               100 * quantile(inside, 0.5),
               inside.empty() ? NAN : 100 * *std::max_element(inside.begin(), inside.end()),
               inside.size());
  for (const auto& [name, c] : inside_piece)
    fmt::print("  {:<16} vertices inside the body: {} of {}\n", name, c.first, c.second);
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
