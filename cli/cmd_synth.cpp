#include "cli/common.h"

namespace sartor::cli {
void register_synth(CLI::App& app) { (void)app; }
}  // namespace sartor::cli
