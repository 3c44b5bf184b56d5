#include "modeling/core/resources.h"

#include <string>

#include "modeling/core/errors.h"

namespace sartor::modeling {

std::string_view resource(std::string_view name) {
  if (auto text = find_resource(name)) return *text;
  throw IoError("no embedded resource named '" + std::string(name) + "'");
}

}  // namespace sartor::modeling
