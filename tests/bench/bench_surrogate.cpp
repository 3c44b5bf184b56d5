// Surrogate benchmark on ANSUR II subjects held out of training: from stature,
// bust/chest, waist (omphalion) and hip (buttock) girths, generate a body and
// compare every other catalogue measurement with an ANSUR counterpart against
// the survey, beside a baseline (a linear regression on the same four inputs
// fitted directly on the ANSUR training rows). Also: inputs reproduced within
// 1 mm, generate time, train time.
//
//   build/tests/bench_surrogate [--train N] [--test M] [--ansur DIR] [--cache DIR]
//                               [--threads T] [--timing-bodies B] [--json]
//
// Subjects are split by id (a hash order): the first N per sex are synthesised
// (cached as model files, by default beside this program) and train the
// surrogate; the next M per sex are held out. --timing-bodies B also times
// training on B bodies (the training bodies repeated, so the cost of a set of
// that size is measured even when fewer were synthesised).
#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <nlohmann/json.hpp>

#include "modeling/core/catalogue.h"
#include "modeling/synth/population.h"
#include "surrogate/generate.h"
#include "surrogate/surrogate.h"
#include "surrogate/training_set.h"

using namespace sartor::modeling;
using namespace sartor::surrogate;

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}
std::uint64_t hash_id(const std::string& id) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : id) h = (h ^ c) * 1099511628211ull;
  return h;
}
// The benchmark's inputs: catalogue name and ANSUR column.
const std::vector<std::pair<std::string, std::string>> kInputs{
    {"stature", "stature"},
    {"bust_girth", "chestcircumference"},
    {"omphalion_waist_girth", "waistcircumference"},
    {"hip_girth", "buttockcircumference"}};
}  // namespace

int main(int argc, char** argv) {
  int n_train = 300, n_test = 200, timing_bodies = 0;
  unsigned threads = 2;
  bool json_out = false;
  std::filesystem::path ansur = std::filesystem::path(SARTOR_SHARED_DATA) / "ansur2";
  std::filesystem::path cache = std::filesystem::path(argv[0]).parent_path() / "surrogate_cache";
  for (int i = 1; i < argc; ++i) {
    const bool has = i + 1 < argc;
    if (!std::strcmp(argv[i], "--json")) json_out = true;
    else if (has && !std::strcmp(argv[i], "--train")) n_train = std::atoi(argv[++i]);
    else if (has && !std::strcmp(argv[i], "--test")) n_test = std::atoi(argv[++i]);
    else if (has && !std::strcmp(argv[i], "--ansur")) ansur = argv[++i];
    else if (has && !std::strcmp(argv[i], "--cache")) cache = argv[++i];
    else if (has && !std::strcmp(argv[i], "--threads")) threads = unsigned(std::atoi(argv[++i]));
    else if (has && !std::strcmp(argv[i], "--timing-bodies")) timing_bodies = std::atoi(argv[++i]);
    else {
      fmt::print(stderr, "unknown argument {}\n", argv[i]);
      return 2;
    }
  }
  if (!std::filesystem::exists(ansur / "ansur2_female_train.csv")) {
    fmt::print(stderr, "bench_surrogate: no ANSUR II files in {}; skipped\n", ansur.string());
    return 0;
  }
  const Catalogue& cat = builtin_catalogue();
  std::vector<int> outputs;  // catalogue entries with ANSUR counterparts, inputs excluded
  for (std::size_t j = 0; j < cat.size(); ++j) {
    const auto& spec = cat.measurements[j];
    if (!spec.ansur_counterpart || spec.ansur.empty()) continue;
    bool is_input = false;
    for (const auto& in : kInputs) is_input |= in.first == spec.name;
    if (!is_input) outputs.push_back(int(j));
  }

  nlohmann::json report = {{"train_per_sex", n_train}, {"test_per_sex", n_test}};
  std::map<std::string, std::vector<double>> err_s, err_b;  // by measurement, both sexes
  std::vector<double> t_gen;
  int tested = 0, within = 0, refused = 0;
  double synth_seconds = 0, train_seconds = 0, fit_seconds = 0;
  int trained_bodies = 0;
  TrainingSet all_train;
  for (Sex sex : {Sex::female, Sex::male}) {
    std::vector<Person> rows = read_ansur(ansur, sex);
    std::sort(rows.begin(), rows.end(), [](const Person& a, const Person& b) {
      return hash_id(a.id) != hash_id(b.id) ? hash_id(a.id) < hash_id(b.id) : a.id < b.id;
    });
    const int ntr = std::min<int>(n_train, int(rows.size()) / 2);
    const int nte = std::min<int>(n_test, int(rows.size()) - ntr);
    std::vector<Person> train_rows(rows.begin(), rows.begin() + ntr);
    std::vector<Person> test_rows(rows.begin() + ntr, rows.begin() + ntr + nte);

    auto t0 = std::chrono::steady_clock::now();
    const TrainingSet set = synthesize_training_set(train_rows, {.threads = threads, .cache_dir = cache});
    synth_seconds += seconds_since(t0);
    all_train.insert(all_train.end(), set.begin(), set.end());
    t0 = std::chrono::steady_clock::now();
    const Surrogate s0 = fit_surrogate(set, sex);
    fit_seconds += seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    const TrainResult tr = train(set, sex, {.threads = threads});
    train_seconds += seconds_since(t0);
    trained_bodies += int(set.size());
    fmt::print(stderr, "{}\n", tr.brief_report());
    const Surrogate& s = tr.surrogate;

    // Baseline: per output, least squares on [1, the four inputs] over the ANSUR training rows.
    std::map<int, Eigen::VectorXd> beta;
    for (int j : outputs) {
      const std::string& col = cat.measurements[std::size_t(j)].ansur;
      std::vector<const Person*> ok;
      for (const auto& p : train_rows) {
        bool good = p.values.count(col) > 0;
        for (const auto& in : kInputs) good = good && p.values.count(in.second) > 0;
        if (good) ok.push_back(&p);
      }
      Eigen::MatrixXd A(Eigen::Index(ok.size()), 5);
      Eigen::VectorXd y(Eigen::Index(ok.size()));
      for (std::size_t i = 0; i < ok.size(); ++i) {
        A(Eigen::Index(i), 0) = 1;
        for (int k = 0; k < 4; ++k) A(Eigen::Index(i), k + 1) = ok[i]->values.at(kInputs[std::size_t(k)].second);
        y[Eigen::Index(i)] = ok[i]->values.at(col);
      }
      beta[j] = A.colPivHouseholderQr().solve(y);
    }

    for (const Person& p : test_rows) {
      std::map<std::string, double> given;
      Eigen::VectorXd x(5);
      x[0] = 1;
      for (int k = 0; k < 4; ++k) {
        given[kInputs[std::size_t(k)].first] = p.values.at(kInputs[std::size_t(k)].second);
        x[k + 1] = p.values.at(kInputs[std::size_t(k)].second);
      }
      ++tested;
      GenerateResult g;
      try {
        const auto tg = std::chrono::steady_clock::now();
        g = generate(s, given);
        t_gen.push_back(seconds_since(tg));
      } catch (const std::exception& e) {
        ++refused;
        fmt::print(stderr, "{} {}: {}\n", to_string(sex), p.id, e.what());
        continue;
      }
      within += g.max_input_error_mm <= 1.0;
      for (int j : outputs) {
        const auto& spec = cat.measurements[std::size_t(j)];
        const auto it = p.values.find(spec.ansur);
        if (it == p.values.end()) continue;
        const double v = g.values[std::size_t(j)].value;
        if (std::isfinite(v)) err_s[spec.name].push_back(std::abs(v - it->second));
        err_b[spec.name].push_back(std::abs(beta[j].dot(x) - it->second));
      }
    }
  }
  // Train time on a set of timing_bodies (the synthesised ones repeated), one sex.
  double timing_seconds = NAN, timing_cpu = NAN;
  if (timing_bodies > 0 && !all_train.empty()) {
    TrainingSet big;
    for (int i = 0; int(big.size()) < timing_bodies; ++i) {
      TrainingBody b = all_train[std::size_t(i) % all_train.size()];
      b.sex = Sex::female;
      b.id += "-copy" + std::to_string(i);
      big.push_back(std::move(b));
    }
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const TrainResult tr = train(big, Sex::female, {.threads = threads});
    timing_seconds = seconds_since(t0);
    timing_cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    fmt::print(stderr, "timing set: {}\n", tr.brief_report());
  }

  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / double(v.size());
  };
  int meeting = 0, compared = 0;
  fmt::print("| measurement | MAE surrogate (mm) | MAE baseline (mm) | ratio |\n|---|---|---|---|\n");
  nlohmann::json per = nlohmann::json::object();
  for (int j : outputs) {
    const std::string& name = cat.measurements[std::size_t(j)].name;
    if (!err_s.count(name)) continue;
    const double ms = mean(err_s[name]), mb = mean(err_b[name]);
    ++compared;
    meeting += ms <= 1.1 * mb;
    fmt::print("| {} | {:.1f} | {:.1f} | {:.2f} |\n", name, ms, mb, ms / mb);
    per[name] = {{"mae_surrogate", ms}, {"mae_baseline", mb}, {"n", err_s[name].size()}};
  }
  const double gen_p50 = quantile(t_gen, 0.5), gen_p95 = quantile(t_gen, 0.95);
  fmt::print(
      "\nheld-out subjects: {} ({} refused); inputs within 1 mm on the mesh: {:.1f}%\n"
      "measurements within 10% of the baseline MAE: {} of {}\n"
      "generate: median {:.1f} ms, p95 {:.1f} ms\n"
      "synthesis of {} training bodies: {:.1f} s wall ({} threads)\n"
      "fit (no CV), both sexes: {:.2f} s; train with 5-fold CV, both sexes: {:.2f} s\n",
      tested, refused, 100.0 * within / std::max(1, tested), meeting, compared, 1000 * gen_p50,
      1000 * gen_p95, trained_bodies, synth_seconds, threads, fit_seconds, train_seconds);
  if (timing_bodies > 0)
    fmt::print("train with 5-fold CV on {} bodies: {:.1f} s wall, {:.1f} s CPU over all threads\n", timing_bodies,
               timing_seconds, timing_cpu);
  if (json_out) {
    report["measurements"] = per;
    report["tested"] = tested;
    report["refused"] = refused;
    report["inputs_within_1mm"] = double(within) / std::max(1, tested);
    report["generate_ms_p50"] = 1000 * gen_p50;
    report["generate_ms_p95"] = 1000 * gen_p95;
    report["train_seconds"] = train_seconds;
    report["timing_bodies_seconds"] = timing_seconds;
    fmt::print("{}\n", report.dump(1));
  }
  return 0;
}
