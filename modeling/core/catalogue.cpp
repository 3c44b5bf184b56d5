#include "modeling/core/catalogue.h"
