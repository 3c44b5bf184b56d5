#include "cli/common.h"

namespace sartor::cli {
void register_scan_sim(CLI::App& app) { (void)app; }
}  // namespace sartor::cli
