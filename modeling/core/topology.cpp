#include "modeling/core/topology.h"
