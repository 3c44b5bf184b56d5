#include "modeling/synth/population.h"
