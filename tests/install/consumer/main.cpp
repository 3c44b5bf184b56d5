// Uses the installed headers and libraries: the catalogue (nlohmann_json and the
// embedded schema), the body template (OpenMesh) and one synthesised body
// (Ceres). Prints a line the driver script checks, exits 0 on success.
#include <cstdio>

#include "modeling/body/build_mesh.h"
#include "modeling/body/check_mesh.h"
#include "modeling/body/template_mesh.h"
#include "modeling/core/catalogue.h"
#include "modeling/synth/population.h"
#include "modeling/synth/synthesize_body.h"

int main() {
  using namespace sartor::modeling;
  const std::size_t n = builtin_catalogue().size();
  const int v = BodyTemplate::builtin().vertex_count();
  const auto people = sample_people(builtin_population(), Sex::female, 1, 7);
  const SynthesisResult body = synthesize_body(people.at(0));
  const MeshCheck check = check_mesh(build_mesh(body.model), {.find_self_intersections = false});
  std::printf("catalogue %zu measurements, template %d vertices, body closed %d, volume %.0f mm3\n",
              n, v, int(check.is_closed), check.volume_mm3);
  return n > 0 && v > 0 && check.is_closed && check.volume_mm3 > 0 ? 0 : 1;
}
