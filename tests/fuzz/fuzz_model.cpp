// libFuzzer target for the feature-model reader (modeling/io/model_io.h). A
// model that parses must validate and survive a write and re-read unchanged; a
// refusal is an InvalidInputError naming the source.
#include <cstddef>
#include <cstdint>
#include <string>

#include "modeling/core/errors.h"
#include "modeling/core/feature_model.h"
#include "modeling/io/model_io.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace sartor;
  using namespace sartor::modeling;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string source = "fuzz.model.json";
  FeatureModel model;
  try {
    model = model_from_json(text, source);
  } catch (const InvalidInputError& e) {
    fuzz::expect_names_source(e.what(), source);
    return 0;
  }
  // What was accepted must be writable and read back the same.
  std::string again;
  try {
    again = model_to_json(model);
  } catch (const InvalidInputError& e) {
    fuzz::finding(std::string("an accepted model cannot be written: ") + e.what());
  }
  const FeatureModel back = model_from_json(again, source);
  if (model_to_json(back) != again) fuzz::finding("a model does not survive a round trip");
  return 0;
}
