#include "modeling/io/model_io.h"
