#include "surrogate/training_set.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <exception>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "modeling/core/errors.h"
#include "modeling/io/model_io.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::surrogate {

namespace fs = std::filesystem;
using namespace sartor::modeling;

namespace {

// Ids go into file names; keep them to safe characters.
std::string file_safe(const std::string& id) {
  std::string out = id;
  for (char& c : out)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '_';
  return out;
}

void make_body(const Person& person, const fs::path& cache_dir, TrainingBody& out) {
  out.sex = person.sex;
  out.id = person.id;
  const fs::path cached =
      cache_dir.empty() ? fs::path()
                        : cache_dir / (to_string(person.sex) + "-" + file_safe(person.id) + ".model.json");
  if (!cached.empty() && fs::exists(cached)) {
    out.model = read_model(cached);
  } else {
    out.model = synthesize_body(person).model;
    if (!cached.empty()) write_model(cached, out.model);
  }
  out.measurements = measure(out.model).values;
}

}  // namespace

TrainingSet synthesize_training_set(const std::vector<Person>& people,
                                    const SynthesizeSetOptions& opts) {
  if (!opts.cache_dir.empty()) {
    std::error_code ec;
    fs::create_directories(opts.cache_dir, ec);
    if (ec || !fs::is_directory(opts.cache_dir))
      throw IoError(fmt::format("{}: cannot create the cache folder", opts.cache_dir.string()));
  }
  TrainingSet set(people.size());
  std::vector<std::exception_ptr> errors(people.size());
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned jobs = std::max(
      1u, std::min<unsigned>(opts.threads == 0 ? hw : opts.threads, unsigned(people.size())));
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  auto worker = [&] {
    for (;;) {
      const std::size_t i = next++;
      if (i >= people.size() || failed) return;
      try {
        make_body(people[i], opts.cache_dir, set[i]);
      } catch (...) {
        errors[i] = std::current_exception();
        failed = true;
      }
      if (opts.on_body) opts.on_body();
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 1; t < jobs; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  // The first failure in input order, so the message does not depend on timing.
  for (std::size_t i = 0; i < people.size(); ++i) {
    if (!errors[i]) continue;
    try {
      std::rethrow_exception(errors[i]);
    } catch (const IoError&) {
      throw;
    } catch (const std::exception& e) {
      throw InvalidInputError(fmt::format("synthesis of {} failed: {}", people[i].id, e.what()));
    }
  }
  return set;
}

TrainingSet read_training_models(const fs::path& dir, std::optional<Sex> sex) {
  if (!fs::is_directory(dir))
    throw IoError(fmt::format("{}: not a folder", dir.string()));
  std::vector<fs::path> models;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 11 && name.ends_with(".model.json")) models.push_back(entry.path());
  }
  std::sort(models.begin(), models.end());
  TrainingSet set;
  for (const fs::path& p : models) {
    const std::string name = p.filename().string();
    const std::string id = name.substr(0, name.size() - 11);
    const fs::path companion = dir / (id + ".json");
    std::ifstream in(companion);
    if (!in)
      throw InvalidInputError(fmt::format(
          "{}: no companion {} giving the body's sex", p.string(), companion.filename().string()));
    std::stringstream text;
    text << in.rdbuf();
    nlohmann::json doc;
    try {
      doc = nlohmann::json::parse(text.str());
    } catch (const nlohmann::json::exception& e) {
      throw InvalidInputError(fmt::format("{}: not JSON: {}", companion.string(), e.what()));
    }
    if (!doc.is_object() || !doc.contains("sex") || !doc["sex"].is_string())
      throw InvalidInputError(fmt::format("{}: no \"sex\" string", companion.string()));
    Sex s;
    try {
      s = parse_sex(doc["sex"].get<std::string>());
    } catch (const InvalidInputError& e) {
      throw InvalidInputError(fmt::format("{}: {}", companion.string(), e.what()));
    }
    if (sex && s != *sex) continue;
    TrainingBody b;
    b.sex = s;
    b.id = doc.contains("id") && doc["id"].is_string() ? doc["id"].get<std::string>() : id;
    b.model = read_model(p);
    b.measurements = measure(b.model).values;
    set.push_back(std::move(b));
  }
  return set;
}

TrainingSet of_sex(const TrainingSet& set, Sex sex) {
  TrainingSet out;
  for (const auto& b : set)
    if (b.sex == sex) out.push_back(b);
  return out;
}

}  // namespace sartor::surrogate
