#include "tests/fuzz/fuzz_common.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <system_error>

namespace sartor::fuzz {
namespace {

namespace fs = std::filesystem;

const fs::path& scratch_folder() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("sartor-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(scratch_folder(), ec);
    });
    return d;
  }();
  return dir;
}

}  // namespace

const fs::path& scratch_file(std::string_view extension) {
  static std::map<std::string, fs::path, std::less<>> files;
  auto it = files.find(extension);
  if (it == files.end()) {
    it = files.emplace(std::string(extension),
                       scratch_folder() / ("input" + std::string(extension))).first;
  }
  return it->second;
}

const fs::path& write_input(std::string_view extension, const std::uint8_t* data,
                            std::size_t size) {
  const fs::path& path = scratch_file(extension);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) finding("cannot write the scratch file " + path.string());
  if (size > 0 && std::fwrite(data, 1, size, f) != size) finding("short write of the scratch file");
  std::fclose(f);
  return path;
}

void expect_names_source(const char* what, std::string_view source) {
  if (std::string_view(what).find(source) == std::string_view::npos) {
    finding(std::string("error message does not name the source '") + std::string(source) +
            "': " + what);
  }
}

void finding(std::string_view problem) {
  std::fprintf(stderr, "sartor fuzz finding: %.*s\n", static_cast<int>(problem.size()),
               problem.data());
  std::abort();
}

}  // namespace sartor::fuzz
