/* The explicit loop: connect, read the plant information, then receive a state, compute,
 * send, until the plant's final state, a limit or Ctrl-C. */
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "args.h"
#include "controller.h"

static volatile sig_atomic_t stop_requested = 0;

static void on_signal(int sig) {
    (void)sig;
    stop_requested = 1;
}

int main(int argc, char **argv) {
    run_args a;
    static controller c; /* large: not on the stack */
    crane_connection *conn = NULL;
    crane_plant_info info;
    crane_plant_state s;
    crane_controller_command cmd;
    crane_status st;
    const char *reason = "interrupted";
    int have_last = 0;

    if (parse_args(argc, argv, &a, &c)) {
        return 2;
    }
    signal(SIGINT, on_signal);
    signal(SIGTERM, on_signal);
    st = crane_connect(a.instance, a.root_path, a.connect_timeout_ms, &conn);
    if (st != CRANE_STATUS_OK) {
        print_crane_error("connect", st);
        return 1;
    }
    crane_info(conn, &info);
    controller_init(&c, &info);
    for (;;) {
        int limit;
        st = crane_receive(conn, a.state_timeout_ms, &s);
        if (st != CRANE_STATUS_OK) {
            if (stop_requested) {
                break;
            }
            print_crane_error("receive", st);
            crane_disconnect(conn);
            return 1;
        }
        if (s.plant_flags & CRANE_PLANT_FLAGS_FINAL) {
            reason = "plant-stopped"; /* the run is over: do not answer */
            break;
        }
        if (s.plant_flags & CRANE_PLANT_FLAGS_PAUSED) {
            if (stop_requested) {
                break;
            }
            continue; /* nothing to answer until the plant resumes */
        }
        if (have_last && s.period_index < c.last.period_index) {
            controller_init(&c, &info); /* the plant was reset: start afresh */
        }
        limit = (a.until_sim_time_s > 0.0 && s.sim_time_s >= a.until_sim_time_s) ||
                (a.max_periods > 0 && c.periods >= a.max_periods);
        memset(&cmd, 0, sizeof cmd);
        cmd.answers_period = s.period_index;
        if (limit || stop_requested) {
            /* Answer the last state with both drives disabled (zeroed), then stop. */
            reason = limit ? "limit" : "interrupted";
            crane_send(conn, &cmd);
            break;
        }
        controller_step(&c, &s, &cmd);
        have_last = 1;
        st = crane_send(conn, &cmd);
        if (st != CRANE_STATUS_OK) {
            print_crane_error("send", st);
            crane_disconnect(conn);
            return 1;
        }
    }
    crane_disconnect(conn);
    if (a.json) {
        controller_print_json(&c, reason, stdout);
    } else {
        fprintf(stderr, "%s after %llu periods\n", reason, (unsigned long long)c.periods);
    }
    return 0;
}
