// The sartor program. This is the only place that catches errors and maps them to
// exit codes: 0 success, 1 failure, 2 usage error.
#include <glog/logging.h>

#include <cstdio>
#include <exception>
#include <iostream>

#include "cli/common.h"
#include "modeling/core/errors.h"

int main(int argc, char** argv) {
  // Ceres logs through glog; its step-by-step warnings are not the user's
  // business (a failed solve reaches them as an error of ours).
  FLAGS_minloglevel = google::GLOG_FATAL;
  google::InitGoogleLogging(argv[0]);
  CLI::App app{"sartor: body scans to a statistical body-shape database, and tape "
               "measurements to a body and a garment prototype"};
  app.set_version_flag("--version", std::string("sartor ") + SARTOR_VERSION);
  app.add_flag("-q,--quiet", sartor::cli::g_quiet, "No logs or progress on stderr");
  app.require_subcommand(1);
  sartor::cli::register_catalogue(app);
  sartor::cli::register_synth(app);
  sartor::cli::register_scan_sim(app);
  sartor::cli::register_export(app);
  sartor::cli::register_population_summary(app);
  sartor::cli::register_measure(app);
  sartor::cli::register_train(app);
  sartor::cli::register_generate(app);
  sartor::cli::register_database(app);
  sartor::cli::register_garment(app);
  sartor::cli::register_view(app);
  sartor::cli::register_report(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const sartor::InvalidInputError& e) {
    std::cerr << "sartor: error: " << e.what() << "\n";
    return 1;
  } catch (const sartor::IoError& e) {
    std::cerr << "sartor: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "sartor: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
