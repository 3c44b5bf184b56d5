#include "cli/common.h"

namespace sartor::cli {
void register_export(CLI::App& app) { (void)app; }
}  // namespace sartor::cli
