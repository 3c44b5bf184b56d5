#include "modeling/body/check_mesh.h"
