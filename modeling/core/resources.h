#pragma once
/// \file Files of schema/ and data/ compiled into the library.

#include <optional>
#include <string_view>

namespace sartor::modeling {

/// The text of an embedded file by its path in the repository
/// ("schema/topology.json"), or nullopt.
std::optional<std::string_view> find_resource(std::string_view name);

/// \brief The text of an embedded file. \throw IoError when there is none.
std::string_view resource(std::string_view name);

}  // namespace sartor::modeling
