// libFuzzer target for the scan and mesh readers (modeling/io/read_scan.h,
// mesh_io.h). One binary per extension (SARTOR_FUZZ_EXT, e.g. ".ply"): the
// extension picks the parser for formats without magic (OBJ, STL, XYZ, CSV), and
// the seeds of each binary start it in one format.
//
// Every input goes through read_scan and read_mesh. Expected: either a result
// that keeps the readers' promises (finite points, at least one; triangles with
// indices inside the vertices) or IoError / InvalidInputError naming the file.
// Anything else (a crash, a sanitizer report, another exception, a broken
// promise) is a finding.
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>

#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/read_scan.h"
#include "tests/fuzz/fuzz_common.h"

#ifndef SARTOR_FUZZ_EXT
#error "define SARTOR_FUZZ_EXT, the file extension this target fuzzes (\".ply\")"
#endif

namespace {

using namespace sartor;
using namespace sartor::modeling;

void check_points(const Points& p, std::string_view what) {
  if (p.rows() == 0) fuzz::finding(std::string(what) + ": success with no points");
  if (p.cols() != 3) fuzz::finding(std::string(what) + ": points are not #P by 3");
  if (!p.allFinite()) fuzz::finding(std::string(what) + ": success with a non-finite point");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // Small caps keep a claimed size from turning into a long but legal parse.
  const std::filesystem::path& path = fuzz::write_input(SARTOR_FUZZ_EXT, data, size);
  const std::string name = path.string();
  try {
    const ScanData scan = read_scan(path, {.max_points = 1'000'000});
    check_points(scan.points, "read_scan");
    if (scan.format.empty()) fuzz::finding("read_scan: no format");
  } catch (const IoError& e) {
    fuzz::expect_names_source(e.what(), name);
  } catch (const InvalidInputError& e) {
    fuzz::expect_names_source(e.what(), name);
  }
  try {
    const TriMesh mesh = read_mesh(path);
    check_points(mesh.vertices, "read_mesh");
    if (mesh.faces.rows() == 0) fuzz::finding("read_mesh: success with no faces");
    if (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= mesh.vertices.rows())
      fuzz::finding("read_mesh: a face index outside the vertices");
  } catch (const IoError& e) {
    fuzz::expect_names_source(e.what(), name);
  }
  return 0;
}
