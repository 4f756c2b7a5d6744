#include "cli.h"
#include <stdio.h>
int cmd_bench_lighting(int argc, char **argv) { (void)argc; (void)argv; fprintf(stderr, "not yet\n"); return CLI_FAIL; }
