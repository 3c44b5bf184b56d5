#include "modeling/synth/synthesize_body.h"
