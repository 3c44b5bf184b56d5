#include "modeling/garment/flatten.h"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <map>
#include <vector>

#include "modeling/core/errors.h"

namespace sartor::modeling {

namespace {

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

}  // namespace

FlattenStrain flatten_strain(const TriMesh& mesh, const Points2& uv) {
  FlattenStrain s;
  std::map<std::pair<int, int>, char> seen;
  double sum2 = 0;
  int count = 0;
  double a3 = 0, a2 = 0;
  for (int f = 0; f < mesh.faces.rows(); ++f) {
    const int i = mesh.faces(f, 0), j = mesh.faces(f, 1), k = mesh.faces(f, 2);
    const Vec3 p = mesh.vertices.row(i), q = mesh.vertices.row(j), r = mesh.vertices.row(k);
    a3 += 0.5 * (q - p).cross(r - p).norm();
    const Vec2 u = uv.row(i), v = uv.row(j), w = uv.row(k);
    const double area = 0.5 * cross2(v - u, w - u);
    a2 += area;
    if (area <= 0) ++s.folded;
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
      if (!seen.emplace(std::make_pair(std::min(a, b), std::max(a, b)), 1).second) continue;
      const double l3 = (mesh.vertices.row(a) - mesh.vertices.row(b)).norm();
      const double l2 = (uv.row(a) - uv.row(b)).norm();
      const double eps = std::abs(l2 / std::max(l3, 1e-12) - 1);
      sum2 += eps * eps, ++count;
      if (eps > s.max) s.max = eps, s.worst_a = a, s.worst_b = b;
    }
  }
  s.rms = count ? std::sqrt(sum2 / count) : 0;
  s.area_change = a3 > 0 ? std::abs(a2 / a3 - 1) : 0;
  return s;
}

FlattenResult flatten_piece(const TriMesh& mesh, const Points2& initial, const FlattenOptions& opts,
                            const std::vector<LengthConstraint>& lengths) {
  const int nv = int(mesh.vertices.rows()), nf = int(mesh.faces.rows());
  SARTOR_ASSERT(initial.rows() == nv);
  // Each triangle laid flat isometrically in its own frame.
  std::vector<std::array<Vec2, 3>> local(nf);
  std::map<std::pair<int, int>, int> edge_faces;
  for (int f = 0; f < nf; ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
      ++edge_faces[{std::min(a, b), std::max(a, b)}];
    }
  for (int f = 0; f < nf; ++f) {
    const Vec3 p = mesh.vertices.row(mesh.faces(f, 0)), q = mesh.vertices.row(mesh.faces(f, 1)),
               r = mesh.vertices.row(mesh.faces(f, 2));
    const Vec3 e1 = q - p, e2 = r - p;
    const double l1 = e1.norm();
    const Vec3 x = e1 / l1;
    const double rx = e2.dot(x);
    const double ry = (e2 - rx * x).norm();
    local[f] = {Vec2(0, 0), Vec2(l1, 0), Vec2(rx, ry)};
  }
  // Edge weights: boundary edges (in one triangle) count more, so seams keep
  // their 3D length and sewn seams match.
  std::vector<std::array<double, 3>> w(nf);
  for (int f = 0; f < nf; ++f)
    for (int e = 0; e < 3; ++e) {
      const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
      w[f][e] = edge_faces[{std::min(a, b), std::max(a, b)}] == 1 ? opts.boundary_weight : 1.0;
    }
  // Global step matrix: sum of w (u_a - u_b)^2, vertex 0 held where it is.
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  auto factor = [&]() {
    std::vector<Eigen::Triplet<double>> trips;
    for (int f = 0; f < nf; ++f)
      for (int e = 0; e < 3; ++e) {
        const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
        const double we = w[f][e];
        trips.emplace_back(a, a, we), trips.emplace_back(b, b, we);
        trips.emplace_back(a, b, -we), trips.emplace_back(b, a, -we);
      }
    trips.emplace_back(0, 0, 1e8);  // anchors the translation
    Eigen::SparseMatrix<double> L(nv, nv);
    L.setFromTriplets(trips.begin(), trips.end());
    solver.compute(L);
    if (solver.info() != Eigen::Success)
      throw SolverError("flattening: the ARAP system could not be factored");
  };

  FlattenResult out;
  out.uv = initial;
  std::vector<Eigen::Matrix2d> rot(nf);
  for (int round = 0; round <= opts.minimax_rounds; ++round) {
    if (round > 0) {
      // Towards the smallest largest strain (iteratively reweighted least
      // squares): an edge's weight grows with its strain over the target.
      double worst = 0;
      for (int f = 0; f < nf; ++f)
        for (int e = 0; e < 3; ++e) {
          const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
          const double l3 = (local[f][e] - local[f][(e + 1) % 3]).norm();
          const double eps = std::abs((out.uv.row(a) - out.uv.row(b)).norm() / l3 - 1);
          worst = std::max(worst, eps);
          const double r = eps / opts.minimax_target;
          w[f][e] *= std::min(1 + r * r, 10.0);
        }
      if (worst <= opts.minimax_target) break;
    }
    factor();
    double prev_energy = 1e300;
    const int iterations = round == 0 ? opts.iterations : opts.minimax_iterations;
    for (int it = 0; it < iterations; ++it) {
      // Local step: the best rotation of each flat triangle onto the current map.
      double energy = 0;
      for (int f = 0; f < nf; ++f) {
        Eigen::Matrix2d S = Eigen::Matrix2d::Zero();
        for (int e = 0; e < 3; ++e) {
          const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
          const Vec2 x = local[f][e] - local[f][(e + 1) % 3];
          const Vec2 u = (out.uv.row(a) - out.uv.row(b)).transpose();
          S += w[f][e] * u * x.transpose();
        }
        // The rotation closest to S (2 x 2 polar decomposition in closed form):
        // the angle atan2(S10 - S01, S00 + S11), its cosine and sine taken by
        // normalising that vector (no trigonometric calls).
        const double c = S(0, 0) + S(1, 1), sn = S(1, 0) - S(0, 1), r = std::hypot(c, sn);
        Eigen::Matrix2d R;
        if (r > 0)
          R << c / r, -sn / r, sn / r, c / r;
        else
          R.setIdentity();
        rot[f] = R;
        for (int e = 0; e < 3; ++e) {
          const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
          const Vec2 x = local[f][e] - local[f][(e + 1) % 3];
          energy += w[f][e] * ((out.uv.row(a) - out.uv.row(b)).transpose() - R * x).squaredNorm();
        }
      }
      out.iterations += 1;
      if (std::abs(prev_energy - energy) <= opts.tolerance * std::max(energy, 1e-12)) break;
      prev_energy = energy;
      // Global step.
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(nv, 2);
      for (int f = 0; f < nf; ++f)
        for (int e = 0; e < 3; ++e) {
          const int a = mesh.faces(f, e), b = mesh.faces(f, (e + 1) % 3);
          const Vec2 d = w[f][e] * (rot[f] * (local[f][e] - local[f][(e + 1) % 3]));
          rhs.row(a) += d.transpose();
          rhs.row(b) -= d.transpose();
        }
      rhs.row(0) += 1e8 * out.uv.row(0);
      const Eigen::MatrixXd sol = solver.solve(rhs);
      if (solver.info() != Eigen::Success) throw SolverError("flattening: the ARAP solve failed");
      out.uv = sol;
    }
  }
  // Seam lengths: min (u - u0)' L (u - u0) subject to len_s(u) = length_s, by
  // Newton steps on the linearised lengths: with G_s the gradient of len_s,
  // du = -sum_s lambda_s L^-1 G_s, where (G_s . L^-1 G_t) lambda = len(u) - length.
  const int nc = int(lengths.size());
  for (int it = 0; nc > 0 && it < 8; ++it) {
    Eigen::VectorXd g(nc);
    std::vector<Eigen::MatrixXd> G(nc, Eigen::MatrixXd::Zero(nv, 2)), Z(nc);
    for (int c = 0; c < nc; ++c) {
      double len = 0;
      for (const auto& [a, b] : lengths[c].edges) {
        const Vec2 d = (out.uv.row(a) - out.uv.row(b)).transpose();
        const double l = d.norm();
        len += l;
        if (l < 1e-12) continue;
        G[c].row(a) += (d / l).transpose();
        G[c].row(b) -= (d / l).transpose();
      }
      g[c] = len - lengths[c].length_mm;
    }
    out.length_error_mm = g.cwiseAbs().maxCoeff();
    if (out.length_error_mm < 1e-4) break;
    for (int c = 0; c < nc; ++c) {
      Z[c] = solver.solve(G[c]);
      if (solver.info() != Eigen::Success)
        throw SolverError("flattening: the seam-length solve failed");
    }
    Eigen::MatrixXd M(nc, nc);
    for (int a = 0; a < nc; ++a)
      for (int b = 0; b < nc; ++b) M(a, b) = (G[a].array() * Z[b].array()).sum();
    const Eigen::VectorXd lambda = M.completeOrthogonalDecomposition().solve(g);
    for (int c = 0; c < nc; ++c) out.uv -= lambda[c] * Z[c];
  }
  out.strain = flatten_strain(mesh, out.uv);
  return out;
}

}  // namespace sartor::modeling
