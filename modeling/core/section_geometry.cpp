#include "modeling/core/section_geometry.h"
