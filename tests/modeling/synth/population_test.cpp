#include "modeling/synth/population.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "modeling/core/errors.h"
#include "tests/helpers.h"

namespace sartor::modeling {
namespace {

struct Ansur {
  std::vector<Person> female, male;
};

// The two training files, read once for the whole suite.
const Ansur& ansur(const std::filesystem::path& data) {
  static const Ansur a{read_ansur(data / "ansur2", Sex::female),
                       read_ansur(data / "ansur2", Sex::male)};
  return a;
}

std::vector<std::string> all_names(const std::vector<Person>& people) {
  std::vector<std::string> names;
  for (const auto& [name, value] : people.front().values) names.push_back(name);
  return names;
}

double mean_of(const std::vector<Person>& people, const std::string& name) {
  double s = 0;
  for (const auto& p : people) s += p.values.at(name);
  return s / static_cast<double>(people.size());
}

double correlation(const std::vector<Person>& people, const std::string& a, const std::string& b) {
  const double ma = mean_of(people, a), mb = mean_of(people, b);
  double sab = 0, saa = 0, sbb = 0;
  for (const auto& p : people) {
    const double da = p.values.at(a) - ma, db = p.values.at(b) - mb;
    sab += da * db;
    saa += da * da;
    sbb += db * db;
  }
  return sab / std::sqrt(saa * sbb);
}

std::size_t index_of(const SexDistribution& d, const std::string& name) {
  for (std::size_t i = 0; i < d.names.size(); ++i)
    if (d.names[i] == name) return i;
  ADD_FAILURE() << "no " << name;
  return 0;
}

// A small synthetic population: three correlated log-normal variables.
std::vector<Person> synthetic_people(Sex sex, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::vector<Person> people;
  for (int i = 0; i < n; ++i) {
    const double size = g(rng);
    Person p;
    p.sex = sex;
    p.id = std::to_string(i);
    p.values["stature"] = 1650 * std::exp(0.04 * size + 0.01 * g(rng));
    p.values["crotchheight"] = 780 * std::exp(0.05 * size + 0.02 * g(rng));
    p.values["weightkg"] = 70 * std::exp(0.15 * g(rng));
    people.push_back(std::move(p));
  }
  return people;
}

PopulationModel synthetic_model() {
  return fit_population(synthetic_people(Sex::female, 200, 1), synthetic_people(Sex::male, 300, 2),
                        {"stature", "crotchheight", "weightkg"}, "synthetic \"test\" model");
}

void expect_close6(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 5.0000001e-6 * std::abs(a) + 1e-300) << what << ": " << a << " vs " << b;
}

void expect_round_trip(const SexDistribution& a, const SexDistribution& b) {
  ASSERT_EQ(a.names, b.names);
  EXPECT_EQ(a.subjects, b.subjects);
  const auto k = static_cast<Eigen::Index>(a.names.size());
  ASSERT_EQ(b.mean_log.size(), k);
  ASSERT_EQ(b.cov_log.rows(), k);
  ASSERT_EQ(b.cov_log.cols(), k);
  for (Eigen::Index i = 0; i < k; ++i) {
    expect_close6(a.mean_log[i], b.mean_log[i], "mean_log");
    expect_close6(a.min[i], b.min[i], "min");
    expect_close6(a.max[i], b.max[i], "max");
    for (Eigen::Index j = 0; j < k; ++j) expect_close6(a.cov_log(i, j), b.cov_log(i, j), "cov_log");
  }
}

TEST(ParseSex, accepts_names_and_initials) {
  EXPECT_EQ(parse_sex("female"), Sex::female);
  EXPECT_EQ(parse_sex("F"), Sex::female);
  EXPECT_EQ(parse_sex("male"), Sex::male);
  EXPECT_EQ(parse_sex("m"), Sex::male);
  EXPECT_EQ(to_string(Sex::female), "female");
  EXPECT_THROW(parse_sex("x"), InvalidInputError);
}

TEST(ReadAnsur, reads_both_training_files_with_weight_in_kg) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const Ansur& a = ansur(data);
  EXPECT_EQ(a.female.size(), 1589u);
  EXPECT_EQ(a.male.size(), 3266u);
  for (const auto* people : {&a.female, &a.male}) {
    for (const Person& p : *people) {
      ASSERT_EQ(p.values.size(), 94u) << p.id;  // 92 lengths, weightkg, age
      EXPECT_FALSE(p.id.empty());
      EXPECT_EQ(p.values.count("Heightin"), 0u);
      EXPECT_EQ(p.values.count("Weightlbs"), 0u);
      EXPECT_EQ(p.values.count("Age"), 0u);
      const double w = p.values.at("weightkg");
      EXPECT_GT(w, 30.0) << p.id;
      EXPECT_LT(w, 180.0) << p.id;
      EXPECT_GE(p.values.at("age"), 17.0) << p.id;
      EXPECT_LT(p.values.at("age"), 70.0) << p.id;
      EXPECT_GT(p.values.at("stature"), 1300.0) << p.id;
      EXPECT_LT(p.values.at("stature"), 2150.0) << p.id;
    }
  }
  EXPECT_EQ(a.female.front().sex, Sex::female);
  EXPECT_EQ(a.male.front().sex, Sex::male);
  // Women are lighter than men on average, in kg (not tenths).
  EXPECT_NEAR(mean_of(a.female, "weightkg"), 68, 8);
  EXPECT_NEAR(mean_of(a.male, "weightkg"), 85, 8);
}

TEST(ReadAnsur, errors_name_the_file_and_line) {
  const auto dir = test::scratch_dir();
  {
    std::ofstream out(dir / "ansur2_female_train.csv");
    out << "subjectid,stature,weightkg,Gender,Age,Heightin\n"
        << "1,1600,655,Female,30,63\n"
        << "2,16x0,700,Female,31,64\n";
  }
  try {
    read_ansur(dir, Sex::female);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("ansur2_female_train.csv:3"), std::string::npos) << msg;
    EXPECT_NE(msg.find("stature"), std::string::npos) << msg;
  }
  {
    std::ofstream out(dir / "ansur2_female_train.csv");
    out << "subjectid,stature,weightkg,Gender,Age,Heightin\n"
        << "1,1600,655,Female,30,63\n"
        << "2,1610,700,Female\n";
  }
  EXPECT_THROW(read_ansur(dir, Sex::female), IoError);
  {
    std::ofstream out(dir / "ansur2_female_train.csv");
    out << "subjectid,stature,weightkg,Gender,Age,Heightin\n"
        << "1,1600,655,Female,30,63\n";
  }
  const auto people = read_ansur(dir, Sex::female);
  ASSERT_EQ(people.size(), 1u);
  EXPECT_EQ(people[0].id, "1");
  EXPECT_DOUBLE_EQ(people[0].values.at("weightkg"), 65.5);
  EXPECT_DOUBLE_EQ(people[0].values.at("age"), 30);
  EXPECT_EQ(people[0].values.count("Heightin"), 0u);
  try {
    read_ansur(dir, Sex::male);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("ansur2_male_train.csv"), std::string::npos);
  }
}

TEST(FitPopulation, mean_stature_of_women_is_about_1628_mm) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const Ansur& a = ansur(data);
  const auto model = fit_population(a.female, a.male, {"stature", "weightkg"}, "test");
  const auto i = index_of(model.female, "stature");
  const double mu = model.female.mean_log[i], var = model.female.cov_log(i, i);
  EXPECT_NEAR(std::exp(mu + var / 2), 1628, 10);  // the log-normal's mean
  EXPECT_NEAR(std::exp(mu), 1628, 10);            // and its median
  EXPECT_EQ(model.female.subjects, 1589);
  EXPECT_EQ(model.male.subjects, 3266);
  EXPECT_GT(std::exp(model.male.mean_log[i]), std::exp(mu) + 100);
  EXPECT_LE(model.female.min[i], model.female.max[i]);
}

TEST(FitPopulation, rejects_missing_and_non_positive_values) {
  auto female = synthetic_people(Sex::female, 10, 3);
  auto male = synthetic_people(Sex::male, 10, 4);
  EXPECT_THROW(fit_population(female, male, {"stature", "bust"}, ""), InvalidInputError);
  female[3].values["stature"] = 0;
  EXPECT_THROW(fit_population(female, male, {"stature"}, ""), InvalidInputError);
  EXPECT_THROW(fit_population(male, male, {"crotchheight"}, ""), InvalidInputError);
}

TEST(SamplePeople, reproduces_means_and_stature_crotch_correlation) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const Ansur& a = ansur(data);
  const auto names = all_names(a.female);
  const auto model = fit_population(a.female, a.male, names, "test");
  for (Sex sex : {Sex::female, Sex::male}) {
    const auto& real = sex == Sex::female ? a.female : a.male;
    const auto people = sample_people(model, sex, 5000, 2024);
    ASSERT_EQ(people.size(), 5000u);
    for (const auto& name : names) {
      // 0.5% is four standard errors of a 5000-draw mean for a measurement with a
      // coefficient of variation of 9%; the few more variable ones (weight, age,
      // waist and abdominal depths, ear protrusion) are held to four standard errors.
      const double m_real = mean_of(real, name), m_synth = mean_of(people, name);
      double ss = 0;
      for (const auto& p : real) ss += (p.values.at(name) - m_real) * (p.values.at(name) - m_real);
      const double cv = std::sqrt(ss / static_cast<double>(real.size() - 1)) / m_real;
      const double tolerance = std::max(0.005, 4 * cv / std::sqrt(5000.0));
      EXPECT_NEAR(m_synth / m_real, 1.0, tolerance) << to_string(sex) << " " << name;
    }
    EXPECT_NEAR(correlation(people, "stature", "crotchheight"),
                correlation(real, "stature", "crotchheight"), 0.03)
        << to_string(sex);
  }
}

TEST(PopulationJson, round_trip_is_exact_to_six_significant_digits) {
  const auto model = synthetic_model();
  const std::string text = population_to_json(model);
  const auto back = population_from_json(text);
  EXPECT_EQ(back.provenance, model.provenance);
  expect_round_trip(model.female, back.female);
  expect_round_trip(model.male, back.male);
  // A summary read back writes the same text.
  EXPECT_EQ(population_to_json(back), text);
}

TEST(PopulationJson, round_trip_of_the_ansur_summary) {
  SARTOR_REQUIRE_SHARED_DATA(data);
  const Ansur& a = ansur(data);
  const auto model = fit_population(a.female, a.male, all_names(a.female), "test");
  const std::string text = population_to_json(model);
  EXPECT_LT(text.size(), 400u * 1024u);
  EXPECT_EQ(text.find("subjectid"), std::string::npos);
  const auto back = population_from_json(text);
  expect_round_trip(model.female, back.female);
  expect_round_trip(model.male, back.male);
}

TEST(PopulationJson, rejects_malformed_summaries) {
  EXPECT_THROW(population_from_json("not json"), IoError);
  EXPECT_THROW(population_from_json("{}"), IoError);
  const auto good = nlohmann::json::parse(population_to_json(synthetic_model()));
  EXPECT_NO_THROW(population_from_json(good.dump()));
  auto broken = good;
  broken["female"]["cov_log_lower"][1].erase(1);  // rows must have i + 1 entries
  EXPECT_THROW(population_from_json(broken.dump()), IoError);
  broken = good;
  broken["male"]["cov_log_lower"][0][0] = -1.0;  // a variance must be positive
  EXPECT_THROW(population_from_json(broken.dump()), IoError);
  broken = good;
  broken["male"]["mean_log"].push_back(1.0);
  EXPECT_THROW(population_from_json(broken.dump()), IoError);
  broken = good;
  broken.erase("format");
  EXPECT_THROW(population_from_json(broken.dump()), IoError);
}

TEST(BuiltinPopulation, has_both_sexes_with_over_90_names) {
  const PopulationModel& model = builtin_population();
  EXPECT_EQ(&model, &builtin_population());
  for (Sex sex : {Sex::female, Sex::male}) {
    const SexDistribution& d = model.of(sex);
    EXPECT_GT(d.names.size(), 90u) << to_string(sex);
    EXPECT_EQ(d.mean_log.size(), static_cast<Eigen::Index>(d.names.size()));
    EXPECT_GT(d.subjects, 1000);
    const auto i = index_of(d, "stature");
    EXPECT_GT(std::exp(d.mean_log[i]), 1500);
    EXPECT_LT(std::exp(d.mean_log[i]), 1850);
    index_of(d, "weightkg");
    index_of(d, "age");
  }
  EXPECT_NE(model.provenance.find("ANSUR II"), std::string::npos);
  EXPECT_EQ(model.provenance.find("/work"), std::string::npos);
}

TEST(SamplePeople, the_same_seed_gives_the_same_people) {
  const PopulationModel& model = builtin_population();
  const auto a = sample_people(model, Sex::female, 20, 7);
  const auto b = sample_people(model, Sex::female, 20, 7);
  const auto prefix = sample_people(model, Sex::female, 5, 7);
  const auto c = sample_people(model, Sex::female, 20, 8);
  ASSERT_EQ(a.size(), 20u);
  EXPECT_EQ(a[0].id, "synth-female-7-000000");
  EXPECT_EQ(a[19].id, "synth-female-7-000019");
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].id, b[i].id);
    EXPECT_EQ(a[i].values, b[i].values);
    EXPECT_EQ(a[i].sex, Sex::female);
    EXPECT_NE(a[i].values, c[i].values);
  }
  for (std::size_t i = 0; i < prefix.size(); ++i) EXPECT_EQ(prefix[i].values, a[i].values);
  const auto m = sample_people(model, Sex::male, 3, 7);
  EXPECT_EQ(m[0].id, "synth-male-7-000000");
  EXPECT_GT(m[0].values.at("stature"), 1400);
  EXPECT_TRUE(sample_people(model, Sex::male, 0, 7).empty());
  EXPECT_THROW(sample_people(model, Sex::male, -1, 7), InvalidInputError);
  EXPECT_THROW(sample_people(model, Sex::male, 1, 7, 0.0), InvalidInputError);
}

TEST(SamplePeople, redraws_beyond_max_mahalanobis_in_one_variable) {
  // With one variable the limit is a plain cut at max_mahalanobis standard deviations.
  PopulationModel model;
  for (SexDistribution* d : {&model.female, &model.male}) {
    d->names = {"stature"};
    d->mean_log = Eigen::VectorXd::Constant(1, std::log(1600.0));
    d->cov_log = Eigen::MatrixXd::Constant(1, 1, 0.05 * 0.05);
    d->min = d->max = Eigen::VectorXd::Constant(1, 1600.0);
    d->subjects = 1;
  }
  const auto people = sample_people(model, Sex::female, 4000, 3, 1.5);
  double lo = 1e9, hi = 0;
  for (const auto& p : people) {
    const double z = std::abs(std::log(p.values.at("stature") / 1600.0)) / 0.05;
    EXPECT_LE(z, 1.5 + 1e-9);
    lo = std::min(lo, p.values.at("stature"));
    hi = std::max(hi, p.values.at("stature"));
  }
  // The cut is near the limit, not far inside it.
  EXPECT_LT(lo, 1600.0 * std::exp(-1.4 * 0.05));
  EXPECT_GT(hi, 1600.0 * std::exp(1.4 * 0.05));
}

}  // namespace
}  // namespace sartor::modeling
