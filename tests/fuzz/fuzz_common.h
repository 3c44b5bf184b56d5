#pragma once
/// \file What the libFuzzer targets share: a scratch file the readers can open
/// (they take paths), and the check that a rejected input was rejected properly.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string_view>

namespace sartor::fuzz {

/// The file each input is written to, `input<extension>` in a folder of this
/// process's own under the temp dir (removed at exit). Created on first use.
const std::filesystem::path& scratch_file(std::string_view extension);

/// Write the fuzzer's bytes to scratch_file(extension) and return its path.
const std::filesystem::path& write_input(std::string_view extension, const std::uint8_t* data,
                                         std::size_t size);

/// A reader refused its input: the message must name the source (the file), as
/// every bad-input message does. Aborts (a finding) when it does not.
void expect_names_source(const char* what, std::string_view source);

/// Abort with `problem` (a finding): for invariants a reader broke on success.
[[noreturn]] void finding(std::string_view problem);

}  // namespace sartor::fuzz
