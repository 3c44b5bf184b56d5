#include "modeling/core/feature_model.h"

#include <algorithm>
#include <cmath>

#include "modeling/core/errors.h"

namespace sartor::modeling {

Vec3 Section::at(double angle, double r) const {
  return centre + r * (std::cos(angle) * reference + std::sin(angle) * side());
}

Eigen::VectorXd FeatureModel::to_vector() const {
  int n = 0;
  for (const auto& s : sections) n += 10 + int(s.radii.size());
  Eigen::VectorXd v(n);
  int i = 0;
  for (const auto& s : sections) {
    v.segment<3>(i) = s.centre, i += 3;
    v.segment<3>(i) = s.normal, i += 3;
    v.segment<3>(i) = s.reference, i += 3;
    v.segment(i, s.radii.size()) = s.radii, i += int(s.radii.size());
    v[i++] = s.tension;
  }
  return v;
}

namespace {
// Orthonormalise (normal, reference) keeping the normal's direction.
void orthonormalise(Section& s) {
  double nn = s.normal.norm();
  s.normal = nn > 1e-12 ? Vec3(s.normal / nn) : Vec3::UnitZ();
  Vec3 r = s.reference - s.reference.dot(s.normal) * s.normal;
  if (r.norm() < 1e-9) {
    r = Vec3::UnitX() - s.normal.x() * s.normal;
    if (r.norm() < 1e-9) r = Vec3::UnitY() - s.normal.y() * s.normal;
  }
  s.reference = r.normalized();
}
}  // namespace

FeatureModel FeatureModel::from_vector(const Topology& topology, const Eigen::VectorXd& v) {
  if (v.size() != topology.parameter_count())
    throw InvalidInputError("feature vector has " + std::to_string(v.size()) +
                            " values; topology " + topology.name + " v" +
                            std::to_string(topology.version) + " needs " +
                            std::to_string(topology.parameter_count()));
  FeatureModel m;
  m.topology_version = topology.version;
  m.sections.resize(topology.sections.size());
  int i = 0;
  for (std::size_t k = 0; k < topology.sections.size(); ++k) {
    auto& s = m.sections[k];
    const int nk = topology.parts[topology.sections[k].part].key_points;
    s.centre = v.segment<3>(i), i += 3;
    s.normal = v.segment<3>(i), i += 3;
    s.reference = v.segment<3>(i), i += 3;
    s.radii = v.segment(i, nk), i += nk;
    s.tension = v[i++];
    orthonormalise(s);
  }
  return m;
}

FeatureModel empty_model(const Topology& topology) {
  FeatureModel m;
  m.topology_version = topology.version;
  m.sections.resize(topology.sections.size());
  for (std::size_t k = 0; k < topology.sections.size(); ++k)
    m.sections[k].radii = Eigen::VectorXd::Ones(topology.parts[topology.sections[k].part].key_points);
  return m;
}

Section interpolate_sections(const Section& a, const Section& b, double f) {
  Section s;
  s.centre = (1 - f) * a.centre + f * b.centre;
  s.normal = (1 - f) * a.normal + f * b.normal;
  s.reference = (1 - f) * a.reference + f * b.reference;
  s.radii = (1 - f) * a.radii + f * b.radii;
  s.tension = (1 - f) * a.tension + f * b.tension;
  orthonormalise(s);
  return s;
}

namespace {
Eigen::VectorXd pack(const Section& s) {
  Eigen::VectorXd v(10 + s.radii.size());
  v << s.centre, s.normal, s.reference, s.radii, s.tension;
  return v;
}
// Harmonic-mean slope at a knot from the secants on either side; zero at an
// extremum, which keeps the interpolant monotone between knots.
double knot_slope(double d0, double d1) {
  if (d0 * d1 <= 0) return 0;
  return 2.0 / (1.0 / d0 + 1.0 / d1);
}
}  // namespace

Section interpolate_sections_smooth(const Section& prev, const Section& a, const Section& b,
                                    const Section& next, double f) {
  const Eigen::VectorXd p0 = pack(prev), p1 = pack(a), p2 = pack(b), p3 = pack(next);
  // Knots at the distances between section centres.
  const double h = std::max((b.centre - a.centre).norm(), 1e-9);
  const double h0 = (a.centre - prev.centre).norm(), h2 = (next.centre - b.centre).norm();
  const double f2 = f * f, f3 = f2 * f;
  const double w00 = 2 * f3 - 3 * f2 + 1, w10 = f3 - 2 * f2 + f, w01 = -2 * f3 + 3 * f2,
               w11 = f3 - f2;
  Eigen::VectorXd v(p1.size());
  for (int i = 0; i < p1.size(); ++i) {
    const double d = (p2[i] - p1[i]) / h;
    const double m1 = h0 > 1e-9 ? knot_slope((p1[i] - p0[i]) / h0, d) : d;
    const double m2 = h2 > 1e-9 ? knot_slope(d, (p3[i] - p2[i]) / h2) : d;
    v[i] = w00 * p1[i] + w10 * h * m1 + w01 * p2[i] + w11 * h * m2;
  }
  Section s;
  const int k = int(a.radii.size());
  s.centre = v.segment<3>(0);
  s.normal = v.segment<3>(3);
  s.reference = v.segment<3>(6);
  s.radii = v.segment(9, k);
  s.tension = v[9 + k];
  orthonormalise(s);
  return s;
}

void validate_model(const Topology& topology, const FeatureModel& model) {
  if (model.sections.size() != topology.sections.size())
    throw InvalidInputError("feature model has " + std::to_string(model.sections.size()) +
                            " sections; topology needs " + std::to_string(topology.sections.size()));
  for (std::size_t k = 0; k < model.sections.size(); ++k) {
    const auto& s = model.sections[k];
    const auto& spec = topology.sections[k];
    const int nk = topology.parts[spec.part].key_points;
    auto bad = [&](const std::string& what) {
      throw InvalidInputError("feature model section '" + spec.name + "': " + what);
    };
    if (s.radii.size() != nk) bad("has " + std::to_string(s.radii.size()) + " radii, needs " + std::to_string(nk));
    if (!s.centre.allFinite() || !s.normal.allFinite() || !s.reference.allFinite() ||
        !s.radii.allFinite() || !std::isfinite(s.tension))
      bad("non-finite value");
    if (std::abs(s.normal.norm() - 1) > 1e-6 || std::abs(s.reference.norm() - 1) > 1e-6 ||
        std::abs(s.normal.dot(s.reference)) > 1e-6)
      bad("frame is not orthonormal");
    if ((s.radii.array() <= 0).any()) bad("radius <= 0");
  }
}

}  // namespace sartor::modeling
