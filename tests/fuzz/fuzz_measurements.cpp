// libFuzzer target for the measurement readers (modeling/io/measurements_io.h):
// Seamly2D .smis / Valentina .vit XML, sartor measurement JSON and FreeSewing
// JSON, through read_measurement_file (which picks the parser by content) and
// the two text parsers directly. A result holds only positive finite values of
// catalogue names; a refusal is an IoError / InvalidInputError naming the source.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include "modeling/core/catalogue.h"
#include "modeling/core/errors.h"
#include "modeling/io/measurements_io.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

using namespace sartor;
using namespace sartor::modeling;

void check_values(const std::map<std::string, double>& values, std::string_view what) {
  const Catalogue& cat = builtin_catalogue();
  for (const auto& [name, value] : values) {
    if (!std::isfinite(value)) fuzz::finding(std::string(what) + ": non-finite " + name);
    if (cat.find(name) < 0) fuzz::finding(std::string(what) + ": unknown name " + name);
  }
}

template <typename Fn>
void expect_clean(Fn&& fn, const std::string& source, std::string_view what) {
  try {
    check_values(fn(), what);
  } catch (const IoError& e) {
    fuzz::expect_names_source(e.what(), source);
  } catch (const InvalidInputError& e) {
    fuzz::expect_names_source(e.what(), source);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path& path = fuzz::write_input(".smis", data, size);
  expect_clean([&] { return read_measurement_file(path); }, path.string(), "read_measurement_file");
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz-input";
  expect_clean([&] { return parse_seamly_measurements(text, source); }, source,
               "parse_seamly_measurements");
  expect_clean([&] { return parse_freesewing_measurements(text, source); }, source,
               "parse_freesewing_measurements");
  return 0;
}
