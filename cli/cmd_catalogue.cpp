#include "cli/common.h"

namespace sartor::cli {
void register_catalogue(CLI::App& app) { (void)app; }
}  // namespace sartor::cli
