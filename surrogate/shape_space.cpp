#include "surrogate/shape_space.h"
