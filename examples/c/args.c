#include "args.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define USAGE \
    "usage: %s [--instance NAME] [--root-path DIR] [--mode vf|dol] [--until S] [--periods N]\n" \
    "          [--slewing-speed RAD_S] [--derricking-speed RAD_S] [--slewing-ramp S]\n" \
    "          [--derricking-ramp S] [--boost V]\n" \
    "          [--connect-timeout-ms MS] [--state-timeout-ms MS] [--json]\n"

static int number(const char *opt, const char *text, double *out) {
    char *end = NULL;
    *out = strtod(text, &end);
    if (end == text || *end != '\0') {
        fprintf(stderr, "error: %s expects a number, got \"%s\"\n", opt, text);
        return 1;
    }
    return 0;
}

int parse_args(int argc, char **argv, run_args *a, controller *c) {
    int i;
    double v;
    memset(a, 0, sizeof *a);
    a->instance = "default";
    a->connect_timeout_ms = 5000;
    a->state_timeout_ms = 2000;
    controller_defaults(c);
    for (i = 1; i < argc; ++i) {
        const char *opt = argv[i];
        const char *val = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(opt, "--json") == 0) {
            a->json = 1;
            continue;
        }
        if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
            printf(USAGE, argv[0]);
            return 1;
        }
        if (val == NULL) {
            fprintf(stderr, "error: %s needs a value\n" USAGE, opt, argv[0]);
            return 1;
        }
        ++i;
        if (strcmp(opt, "--instance") == 0) {
            a->instance = val;
        } else if (strcmp(opt, "--root-path") == 0) {
            a->root_path = val;
        } else if (strcmp(opt, "--mode") == 0) {
            if (strcmp(val, "vf") == 0) {
                c->mode = MODE_VF;
            } else if (strcmp(val, "dol") == 0) {
                c->mode = MODE_DOL;
            } else {
                fprintf(stderr, "error: --mode is vf or dol, got \"%s\"\n", val);
                return 1;
            }
        } else {
            if (number(opt, val, &v)) {
                return 1;
            }
            if (strcmp(opt, "--until") == 0) {
                a->until_sim_time_s = v;
            } else if (strcmp(opt, "--periods") == 0) {
                a->max_periods = (uint64_t)v;
            } else if (strcmp(opt, "--connect-timeout-ms") == 0) {
                a->connect_timeout_ms = (uint32_t)v;
            } else if (strcmp(opt, "--state-timeout-ms") == 0) {
                a->state_timeout_ms = (uint32_t)v;
            } else if (strcmp(opt, "--slewing-speed") == 0) {
                c->vf[0].target_speed_rad_s = v;
            } else if (strcmp(opt, "--derricking-speed") == 0) {
                c->vf[1].target_speed_rad_s = v;
            } else if (strcmp(opt, "--slewing-ramp") == 0) {
                c->vf[0].ramp_time_s = v;
            } else if (strcmp(opt, "--derricking-ramp") == 0) {
                c->vf[1].ramp_time_s = v;
            } else if (strcmp(opt, "--boost") == 0) {
                c->vf[0].boost_v = v;
                c->vf[1].boost_v = v;
            } else {
                fprintf(stderr, "error: unknown option %s\n" USAGE, opt, argv[0]);
                return 1;
            }
        }
    }
    return 0;
}

void print_crane_error(const char *what, crane_status status) {
    fprintf(stderr, "error: %s: %s: %s\n", what, crane_status_name(status),
            crane_last_error_message());
}
