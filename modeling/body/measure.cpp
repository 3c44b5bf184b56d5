#include "modeling/body/measure.h"
