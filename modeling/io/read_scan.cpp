#include "modeling/io/read_scan.h"
