// Synthesis and simulated-scan benchmark: how closely bodies synthesised from
// ANSUR II rows reproduce the survey (every catalogue counterpart), how many
// meshes are free of self-intersections, and the time per body.
//
//   build/tests/bench_synth [--per-sex N] [--ansur DIR] [--points P] [--detail 1|2|3]
//
// --detail 1 lists every body that misses a target by more than 2 mm or has
// self-intersecting faces (on the mesh, or on the rings' own surface before
// build_mesh untangles it), with the signed errors; --detail 2 also says between
// which parts the ring surface's faces cross (a face belongs to the last part among
// its vertices); --detail 3 also lists up to 8 crossing face pairs as
// part:ring:sample per vertex.
//
// Without ../shared/data (or --ansur) it draws people from the committed summary.
#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "modeling/body/build_mesh.h"
#include "modeling/body/check_mesh.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"

using namespace sartor::modeling;

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}
}  // namespace

int main(int argc, char** argv) {
  int per_sex = 100;
  std::size_t points = 400'000;
  bool detail = false, detail_parts = false, detail_faces = false;
  std::filesystem::path ansur = std::filesystem::path(SARTOR_SHARED_DATA) / "ansur2";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--per-sex")) per_sex = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--ansur")) ansur = argv[i + 1];
    else if (!std::strcmp(argv[i], "--points")) points = std::size_t(std::atol(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--detail")) {
      const int level = std::atoi(argv[i + 1]);
      detail = level >= 1, detail_parts = level >= 2, detail_faces = level >= 3;
    }
  }
  const bool have_ansur = std::filesystem::exists(ansur / "ansur2_female_train.csv");
  std::map<std::string, std::vector<double>> errors;
  std::vector<double> t_synth, t_build, t_scan, t_check;
  std::vector<double> untangled_shift, untangled_moved;
  int bodies = 0, all_within = 0, clean = 0;
  for (Sex sex : {Sex::female, Sex::male}) {
    std::vector<Person> people;
    if (have_ansur) {
      const auto rows = read_ansur(ansur, sex);
      const int stride = std::max<int>(1, int(rows.size()) / per_sex);
      for (int i = 0; i < per_sex && i * stride < int(rows.size()); ++i) people.push_back(rows[i * stride]);
    } else {
      people = sample_people(builtin_population(), sex, per_sex, 11);
    }
    for (std::size_t i = 0; i < people.size(); ++i) {
      SynthesisOptions opts;
      opts.arm_abduction_deg = 15 + 30.0 * double(i) / double(people.size());
      auto t0 = std::chrono::steady_clock::now();
      const auto res = synthesize_body(people[i], opts);
      t_synth.push_back(seconds_since(t0));
      bool all = true;
      for (const auto& [name, e] : res.errors) {
        errors[name].push_back(std::abs(e));
        all &= std::abs(e) <= 2.0;
      }
      all_within += all;
      t0 = std::chrono::steady_clock::now();
      const TriMesh mesh = build_mesh(res.model);
      t_build.push_back(seconds_since(t0));
      t0 = std::chrono::steady_clock::now();
      const int crossing = check_mesh(mesh).self_intersections;
      t_check.push_back(seconds_since(t0));
      clean += crossing == 0;
      // The rings' own surface, before build_mesh untangles it: where it crosses
      // itself and how far untangling moved vertices.
      const TriMesh ring_mesh_before = assemble_ring_mesh(evaluate_rings(res.model));
      TriMesh ring_mesh = ring_mesh_before;
      const MeshCheck mesh_check = check_mesh(ring_mesh, {.max_reported_pairs = detail_faces ? 8 : 0});
      const int ring_crossing = mesh_check.self_intersections;
      if (ring_crossing > 0) {
        const UntangleReport rep = untangle_mesh(ring_mesh);
        untangled_shift.push_back(rep.max_shift_mm);
        untangled_moved.push_back(rep.moved_vertices);
      }
      if (detail && (!all || crossing > 0 || ring_crossing > 0)) {
        std::string misses;
        for (const auto& [name, e] : res.errors)
          if (std::abs(e) > 2.0) misses += fmt::format(" {} {:+.1f} (target {:.0f})", name, e, res.targets.at(name));
        fmt::print(stderr, "{} {} {}: {} crossing face pairs ({} on the ring surface);{}\n",
                   sex == Sex::female ? "female" : "male", i, people[i].id, crossing, ring_crossing, misses);
        if (ring_crossing > 0 && detail_parts) {
          const TriMesh& mesh = ring_mesh_before;
          const auto& tm = BodyTemplate::builtin();
          const auto& src = tm.sources();
          const auto& topo = builtin_topology();
          // Group of a face: the highest part index among its vertices (seam: torso).
          std::map<int, std::vector<int>> groups;
          for (int f = 0; f < mesh.faces.rows(); ++f) {
            int g = 0;
            for (int j = 0; j < 3; ++j) g = std::max(g, src[mesh.faces(f, j)].part);
            groups[g].push_back(f);
          }
          auto count = [&](const std::vector<int>& fs) {
            TriMesh sub;
            sub.vertices = mesh.vertices;
            sub.faces.resize(int(fs.size()), 3);
            for (int k = 0; k < int(fs.size()); ++k) sub.faces.row(k) = mesh.faces.row(fs[k]);
            return check_mesh(sub).self_intersections;
          };
          std::map<int, int> self;
          for (auto& [g, fs] : groups) self[g] = count(fs);
          for (auto& [g, fs] : groups) {
            if (self[g]) fmt::print(stderr, "   within {}: {}\n", topo.parts[g].name, self[g]);
            for (auto& [h, hs] : groups) {
              if (h <= g) continue;
              std::vector<int> both = fs;
              both.insert(both.end(), hs.begin(), hs.end());
              const int n = count(both) - self[g] - self[h];
              if (n) fmt::print(stderr, "   {} x {}: {}\n", topo.parts[g].name, topo.parts[h].name, n);
            }
          }
          // A face as part:ring:sample of each of its vertices (seam i, pole).
          auto where = [&](int f) {
            std::string w;
            for (int j = 0; j < 3; ++j) {
              const auto& s = src[mesh.faces(f, j)];
              if (s.seam >= 0) w += fmt::format(" seam{}", s.seam);
              else if (s.pole_of >= 0) w += fmt::format(" pole:{}", topo.parts[s.pole_of].name);
              else w += fmt::format(" {}:{}:{}", topo.parts[s.part].name, s.ring, s.sample);
            }
            return w;
          };
          for (const auto& [a, b] : mesh_check.intersecting_pairs)
            fmt::print(stderr, "     face{} x{}\n", where(a), where(b));
        }
      }
      if (i % 10 == 0) {  // scanning is the same work for every body: sample it
        t0 = std::chrono::steady_clock::now();
        const auto scan = simulate_scan(mesh, {.target_points = points, .dimples = {res.navel}}, 1000 + i);
        t_scan.push_back(seconds_since(t0));
      }
      ++bodies;
    }
  }
  fmt::print("# bench_synth: {} bodies ({} per sex) from {}\n\n", bodies, per_sex,
             have_ansur ? "ANSUR II training rows" : "the committed population summary");
  fmt::print("| measurement | median abs error (mm) | p95 (mm) | max (mm) | within 2 mm |\n|---|---|---|---|---|\n");
  for (const auto& [name, v] : errors) {
    const double within = double(std::count_if(v.begin(), v.end(), [](double e) { return e <= 2; })) / v.size();
    fmt::print("| {} | {:.2f} | {:.2f} | {:.2f} | {:.1f}% |\n", name, quantile(v, 0.5), quantile(v, 0.95),
               quantile(v, 1.0), 100 * within);
  }
  fmt::print("\nbodies with every target within 2 mm: {}/{} ({:.1f}%)\n", all_within, bodies,
             100.0 * all_within / bodies);
  fmt::print("meshes free of self-intersections: {}/{} ({:.1f}%)\n", clean, bodies, 100.0 * clean / bodies);
  fmt::print("ring surfaces crossing themselves before untangling: {}/{}; untangling moved median {:.0f}, "
             "max {:.0f} vertices, furthest median {:.1f} mm, max {:.1f} mm\n",
             untangled_shift.size(), bodies, quantile(untangled_moved, 0.5), quantile(untangled_moved, 1.0),
             quantile(untangled_shift, 0.5), quantile(untangled_shift, 1.0));
  fmt::print("synthesis per body: median {:.0f} ms, p95 {:.0f} ms\n", 1e3 * quantile(t_synth, 0.5),
             1e3 * quantile(t_synth, 0.95));
  fmt::print("build_mesh (untangling included) per body: median {:.0f} ms, max {:.0f} ms\n",
             1e3 * quantile(t_build, 0.5), 1e3 * quantile(t_build, 1.0));
  fmt::print("mesh check with self-intersections per body: median {:.0f} ms\n", 1e3 * quantile(t_check, 0.5));
  fmt::print("simulated scan ({} points) per body: median {:.0f} ms\n", points, 1e3 * quantile(t_scan, 0.5));
  return 0;
}
