#include "modeling/core/cardinal_spline.h"
