#include "modeling/core/feature_model.h"
