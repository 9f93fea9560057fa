/* The firmware-style controller: the application supplies only control_step (like the ISR
 * of a drive's firmware) and an init; crane_run does the loop, the timing report and Ctrl-C. */
#include <stdio.h>

#include "args.h"
#include "controller.h"

/* Called once per control period; `ctx` is the pointer given to crane_run. */
static void control_step(const crane_plant_state *s, crane_controller_command *c, void *ctx) {
    controller_step((controller *)ctx, s, c);
}

/* Called at connect and after a plant reset. */
static void control_init(const crane_plant_info *info, void *ctx) {
    controller_init((controller *)ctx, info);
}

int main(int argc, char **argv) {
    run_args a;
    static controller c;
    crane_run_options o = crane_run_options_default();
    crane_run_summary summary;
    crane_status st;
    static const char *const reasons[] = {"interrupted", "limit", "plant-stopped"};

    if (parse_args(argc, argv, &a, &c)) {
        return 2;
    }
    o.root_path = a.root_path;
    o.connect_timeout_ms = a.connect_timeout_ms;
    o.state_timeout_ms = a.state_timeout_ms;
    o.until_sim_time_s = a.until_sim_time_s;
    o.max_periods = a.max_periods;
    o.init = control_init;
    o.print_timing = !a.json;
    st = crane_run(a.instance, &o, control_step, &c, &summary);
    if (st != CRANE_STATUS_OK) {
        print_crane_error("run", st);
        return 1;
    }
    if (a.json) {
        controller_print_json(&c, reasons[summary.stop_reason % 3], stdout);
    }
    return 0;
}
