#include "modeling/body/build_mesh.h"
