#include "modeling/synth/simulate_scan.h"
