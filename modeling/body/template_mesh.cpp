#include "modeling/body/template_mesh.h"
