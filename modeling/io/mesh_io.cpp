#include "modeling/io/mesh_io.h"
