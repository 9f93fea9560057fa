/* Command line of the C example controllers (the same options as the Rust examples). */
#ifndef CRANE_EXAMPLE_ARGS_H
#define CRANE_EXAMPLE_ARGS_H

#include <stdint.h>

#include "controller.h"

typedef struct {
    const char *instance;       /* --instance NAME (default "default") */
    const char *root_path;      /* --root-path DIR (default: NULL, the SDK's rule) */
    double until_sim_time_s;    /* --until S: stop after this simulated time (0: none) */
    uint64_t max_periods;       /* --periods N (0: none) */
    uint32_t connect_timeout_ms; /* --connect-timeout-ms (default 5000) */
    uint32_t state_timeout_ms;  /* --state-timeout-ms (default 2000) */
    int json;                   /* --json: print the run's figures as JSON on stdout */
} run_args;

/* Parse argv into `a` and the controller settings `c` (defaults applied first). Prints the
 * usage or the error and returns nonzero on a bad or a --help command line. */
int parse_args(int argc, char **argv, run_args *a, controller *c);

/* Print "error: CRANE_STATUS_X: message" for a failed crane_* call. */
void print_crane_error(const char *what, crane_status status);

#endif
