#include "cli/common.h"

namespace sartor::cli {
void register_population_summary(CLI::App& app) { (void)app; }
}  // namespace sartor::cli
