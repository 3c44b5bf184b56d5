#include "db/ingest.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cctype>
#include <random>
#include <set>
#include <thread>
#include <unordered_set>
#include <variant>

#include "db/sha256.h"
#include "db/store.h"
#include "db/stream.h"
#include "modeling/body/build_mesh.h"
#include "modeling/core/errors.h"
#include "modeling/io/mesh_io.h"
#include "modeling/io/read_scan.h"
#include "modeling/synth/population.h"
#include "modeling/synth/simulate_scan.h"
#include "modeling/synth/synthesize_body.h"

namespace sartor::db {

namespace fs = std::filesystem;
using namespace sartor::modeling;

namespace {

using Status = IngestEvent::Status;

// What a worker hands the writer.
struct Work {
  IngestEvent event;           // name, and status skipped/failed when decided early
  ScanInfo scan;               // content hash empty when the file could not be read
  std::optional<PreparedBody> body;
};

unsigned resolve_jobs(unsigned jobs) {
  return jobs ? jobs : std::max(1u, std::thread::hardware_concurrency());
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::unordered_set<std::string> ok_hashes(Database& db) {
  std::unordered_set<std::string> out;
  Statement q = db.prepare("SELECT content_hash FROM scans WHERE status = 'ok'");
  while (q.step()) out.insert(q.column_text(0));
  return out;
}

bool subject_exists(Database& db, const std::string& external_id) {
  Statement q = db.prepare("SELECT 1 FROM subjects WHERE external_id = ?");
  q.bind(1, external_id);
  return q.step();
}

// The writer's half, shared by ingest and populate: store, or record the failure.
void write(Database& db, Work&& w, IngestSummary& summary,
           const std::function<void(const IngestEvent&)>& on_event) {
  IngestEvent& e = w.event;
  if (e.status == Status::stored && w.body) {
    try {
      // A scan that repeats one stored earlier in this run.
      if (auto old = find_scan(db, w.scan.content_hash); old && old->status == "ok") {
        e.status = Status::skipped;
        e.subject_id = old->subject_id.value_or(0);
        e.message = fmt::format("already stored as subject {}", e.subject_id);
      } else {
        try {
          e.subject_id = insert_body(db, *w.body);
          e.mesh_bytes = w.body->mesh.blob.size();
        } catch (const std::exception&) {
          // Another process (a second ingest on the same database) may have
          // stored the same scan between the look-up and the insert: that is
          // a skip, not a failure.
          auto now = find_scan(db, w.scan.content_hash);
          if (!now || now->status != "ok") throw;
          e.status = Status::skipped;
          e.subject_id = now->subject_id.value_or(0);
          e.message = fmt::format("stored meanwhile by another process as subject {}", e.subject_id);
        }
      }
    } catch (const InvalidInputError& err) {
      e.status = Status::failed;
      e.message = err.what();
    }
  }
  if (e.status == Status::failed && !w.scan.content_hash.empty())
    e.recorded = record_failed_scan(db, w.scan, e.message);
  switch (e.status) {
    case Status::stored:
      ++summary.stored;
      summary.mesh_bytes += e.mesh_bytes;
      break;
    case Status::skipped: ++summary.skipped; break;
    case Status::failed:
      ++summary.failed;
      summary.failures.push_back(e);
      break;
  }
  if (on_event) on_event(e);
}

std::string error_text(const std::exception& e) { return e.what(); }

bool valid_sex(const std::string& s) { return s == "female" || s == "male" || s == "unknown"; }

}  // namespace

std::vector<fs::path> collect_scan_files(const std::vector<std::string>& inputs) {
  static const std::set<std::string> kExt = {".ply", ".obj", ".stl", ".xyz", ".asc", ".txt",
                                             ".pts", ".csv", ".drc", ".glb"};
  std::vector<fs::path> out;
  for (const auto& in : inputs) {
    const fs::path p(in);
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> found;
      for (const auto& entry : fs::directory_iterator(p, ec)) {
        if (!entry.is_regular_file()) continue;
        std::string ext = entry.path().extension().string();
        for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
        if (kExt.count(ext)) found.push_back(entry.path());
      }
      if (ec) throw IoError(fmt::format("{}: cannot list the folder: {}", in, ec.message()));
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else if (fs::exists(p, ec)) {
      out.push_back(p);
    } else {
      throw InvalidInputError(fmt::format("{}: no such file or folder", in));
    }
  }
  if (out.empty()) throw InvalidInputError("no scan files found in the inputs given");
  return out;
}

IngestSummary ingest_scans(Database& db, const std::vector<fs::path>& files,
                           const ScanProcessor& processor, const IngestOptions& opts) {
  if (!valid_sex(opts.sex)) throw InvalidInputError(fmt::format("--sex '{}': expected female, male or unknown", opts.sex));
  if (!opts.subject.empty() && files.size() != 1)
    throw InvalidInputError(fmt::format("--subject names one subject, but {} scans were given", files.size()));
  if (!processor) throw InvalidInputError("ingest needs a scan processor");
  const auto t0 = std::chrono::steady_clock::now();
  const auto stored = ok_hashes(db);
  const unsigned jobs = resolve_jobs(opts.jobs);

  auto make = [&](std::size_t i) -> Work {
    Work w;
    const fs::path& file = files[i];
    w.event.name = file.filename().string();
    w.scan.file_name = w.event.name;
    w.scan.pipeline_version = opts.pipeline_version;
    try {
      const std::string bytes = modeling::detail::read_file(file);
      w.scan.content_hash = sha256_hex(bytes);
      if (stored.count(w.scan.content_hash)) {
        w.event.status = Status::skipped;
        w.event.message = "already stored (same content)";
        return w;
      }
      const ScanData data = read_scan(file);
      w.scan.point_count = static_cast<std::int64_t>(data.points.rows());
      ScanResult r = processor(data.points, w.event.name);
      w.scan.units = r.report.unit.empty() ? "mm" : r.report.unit;
      NewBody body;
      body.subject.external_id = opts.subject.empty() ? file.stem().string() : opts.subject;
      body.subject.sex = opts.sex;
      body.subject.age = opts.age;
      body.subject.source = "scan";
      body.scan = w.scan;
      body.model = std::move(r.model);
      body.measurements = std::move(r.measured.values);
      body.vertices = std::move(r.mesh.vertices);
      w.body = prepare_body(body, opts.mesh);
    } catch (const std::exception& e) {
      w.event.status = Status::failed;
      w.event.message = error_text(e);
    }
    return w;
  };

  IngestSummary summary;
  std::function<Work(std::size_t)> make_fn = make;
  std::function<void(Work&&)> consume = [&](Work&& w) {
    // The file stem may already name another subject (a.ply and a.obj); keep both.
    if (w.body && opts.subject.empty() && subject_exists(db, w.body->subject.external_id))
      w.body->subject.external_id += "-" + w.scan.content_hash.substr(0, 8);
    write(db, std::move(w), summary, opts.on_event);
  };
  detail::stream_items<Work>(files.size(), jobs, 2 * std::size_t(jobs), make_fn, consume);
  summary.seconds = seconds_since(t0);
  return summary;
}

IngestSummary populate(Database& db, const PopulateOptions& opts) {
  if (opts.count < 1) throw InvalidInputError(fmt::format("--count {} must be at least 1", opts.count));
  if (opts.sex != "female" && opts.sex != "male" && opts.sex != "both")
    throw InvalidInputError(fmt::format("--sex '{}': expected female, male or both", opts.sex));
  if (!opts.direct && !opts.processor) throw InvalidInputError("populate without --direct needs a scan processor");
  if (!opts.direct && opts.points < 1000)
    throw InvalidInputError(fmt::format("--points {} is too few for a body scan (at least 1000)", opts.points));
  const auto t0 = std::chrono::steady_clock::now();

  // Everyone is drawn up front (cheap), so the people do not depend on threads:
  // the N asked for, then a reserve per sex that stands in, in order, for
  // people the pipeline refuses (so the database gets N people, and a re-run
  // with the same seed finds the same ones).
  const PopulationModel& pop = builtin_population();
  const std::size_t n = std::size_t(opts.count);
  const std::size_t reserve = std::max<std::size_t>(4, n / 10);
  auto draw = [&](Sex sex, std::size_t k, std::uint64_t purpose) {
    return sample_people(pop, sex, int(k), opts.seed * 1000003u + purpose);
  };
  // Body i's randomness comes from the seed and i only: the reserve's indices
  // follow the N main ones (alternating sexes as they do).
  struct Entry {
    Person person;
    std::size_t index;
  };
  std::vector<Entry> people;
  std::vector<Entry> spare[2];  // female, male
  auto name = [&](Person& p, std::size_t k) {
    p.id = fmt::format("synth-{}-{}-{:06d}", to_string(p.sex), opts.seed, k);
  };
  if (opts.sex == "both") {
    const std::size_t nf = (n + 1) / 2, nm = n / 2;
    auto f = draw(Sex::female, nf + reserve, 1), m = draw(Sex::male, nm + reserve, 2);
    for (std::size_t k = 0; k < f.size(); ++k) name(f[k], k);
    for (std::size_t k = 0; k < m.size(); ++k) name(m[k], k);
    for (std::size_t i = 0; i < n; ++i) people.push_back({i % 2 == 0 ? f[i / 2] : m[i / 2], i});
    for (std::size_t j = 0; j < reserve; ++j) {
      spare[0].push_back({f[nf + j], n + 2 * j});
      spare[1].push_back({m[nm + j], n + 2 * j + 1});
    }
  } else {
    const Sex sex = parse_sex(opts.sex);
    auto all = draw(sex, n + reserve, sex == Sex::female ? 1 : 2);
    for (std::size_t k = 0; k < all.size(); ++k) name(all[k], k);
    for (std::size_t i = 0; i < n; ++i) people.push_back({all[i], i});
    for (std::size_t j = 0; j < reserve; ++j) spare[sex == Sex::female ? 0 : 1].push_back({all[n + j], n + j});
  }
  std::unordered_set<std::string> present;
  {
    Statement q = db.prepare("SELECT external_id FROM subjects WHERE external_id LIKE 'synth-%'");
    while (q.step()) present.insert(q.column_text(0));
  }
  const std::string source = opts.direct ? "populate --direct" : "populate";

  std::vector<Entry> batch = std::move(people);
  auto make = [&](std::size_t item) -> Work {
    const Person& person = batch[item].person;
    const std::size_t i = batch[item].index;
    Work w;
    w.event.name = person.id;
    if (present.count(person.id)) {
      w.event.status = Status::skipped;
      w.event.message = "already stored";
      return w;
    }
    // Per-body randomness from the seed and the index only.
    const std::uint64_t body_seed = opts.seed * 0x9E3779B97F4A7C15ull + i * 0xBF58476D1CE4E5B9ull + 7;
    std::mt19937_64 rng(body_seed);
    const double abduction = std::uniform_real_distribution<double>(15, 45)(rng);
    try {
      const SynthesisResult syn = synthesize_body(person, {.arm_abduction_deg = abduction});
      NewBody body;
      body.subject.external_id = person.id;
      body.subject.sex = to_string(person.sex);
      if (auto it = person.values.find("age"); it != person.values.end()) body.subject.age = it->second;
      body.subject.source = source;
      if (opts.direct) {
        body.model = syn.model;
        body.measurements = syn.measured.values;
        body.vertices = build_mesh(syn.model).vertices;
        const Eigen::VectorXd v = syn.model.to_vector();
        w.scan.content_hash = sha256_hex(std::string_view(reinterpret_cast<const char*>(v.data()),
                                                          std::size_t(v.size()) * sizeof(double)));
        w.scan.file_name = person.id + " (synthesised, not scanned)";
        w.scan.point_count = 0;
        w.scan.units = "mm";
        w.scan.pipeline_version = "synthesize_body (direct)";
      } else {
        const ScanSimResult sim = simulate_scan(build_mesh(syn.model), {.target_points = opts.points, .dimples = {syn.navel}}, rng());
        const Points& pts = sim.points;
        w.scan.content_hash = sha256_hex(std::string_view(reinterpret_cast<const char*>(pts.data()),
                                                          std::size_t(pts.size()) * sizeof(double)));
        w.scan.file_name = person.id + ".scan (in memory)";
        w.scan.point_count = pts.rows();
        w.scan.pipeline_version = opts.pipeline_version;
        ScanResult r = opts.processor(pts, w.scan.file_name);
        w.scan.units = r.report.unit.empty() ? "mm" : r.report.unit;
        body.model = std::move(r.model);
        body.measurements = std::move(r.measured.values);
        body.vertices = std::move(r.mesh.vertices);
      }
      body.scan = w.scan;
      w.body = prepare_body(body, opts.mesh);
    } catch (const std::exception& e) {
      w.event.status = Status::failed;
      w.event.message = person.id + ": " + error_text(e);
    }
    return w;
  };

  IngestSummary summary;
  const unsigned jobs = resolve_jobs(opts.jobs);
  std::function<Work(std::size_t)> make_fn = make;
  std::size_t next[2] = {0, 0};
  while (!batch.empty()) {
    // A refused person is replaced by the next of the same sex from the reserve.
    std::vector<Entry> again;
    std::function<void(Work&&)> consume = [&](Work&& w) {
      const bool female = w.event.name.rfind("synth-female-", 0) == 0;
      const std::size_t failed_before = summary.failed;
      write(db, std::move(w), summary, opts.on_event);
      if (summary.failed == failed_before) return;
      auto& pool = spare[female ? 0 : 1];
      std::size_t& k = next[female ? 0 : 1];
      if (k < pool.size()) {
        again.push_back(pool[k++]);
        ++summary.replaced;
      }
    };
    detail::stream_items<Work>(batch.size(), jobs, 2 * std::size_t(jobs), make_fn, consume);
    batch = std::move(again);
  }
  summary.seconds = seconds_since(t0);
  return summary;
}

}  // namespace sartor::db
