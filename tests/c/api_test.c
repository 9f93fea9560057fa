/* The C API seen from C against a running realtime plant (argv[1] = its instance): error codes
 * and messages, observer and controller connections, receive and send, and the control
 * service (pause, resume, reset, a refused request). Prints "api test passed" or the first
 * failed check, and exits nonzero on failure. Built and run by tests/tests/c_controllers.rs. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "crane_hil.h"

#define CHECK(cond, what)                                                                     \
    do {                                                                                      \
        if (!(cond)) {                                                                        \
            fprintf(stderr, "FAIL line %d: %s (%s; last error: %s)\n", __LINE__, what, #cond, \
                    crane_last_error_message());                                              \
            return 1;                                                                         \
        }                                                                                     \
    } while (0)

/* Receive states until one has (flags & mask) == want; at most `tries` states. */
static int wait_flags(crane_connection *c, uint32_t mask, uint32_t want, int tries,
                      crane_plant_state *s) {
    int k;
    for (k = 0; k < tries; ++k) {
        if (crane_receive(c, 5000, s) != CRANE_STATUS_OK) {
            return 0;
        }
        if ((s->plant_flags & mask) == want) {
            return 1;
        }
    }
    return 0;
}

int main(int argc, char **argv) {
    const char *inst;
    crane_connection *obs = NULL, *ctl = NULL, *bogus = (crane_connection *)&argc;
    crane_control *control = NULL;
    crane_plant_info info;
    crane_plant_state s;
    crane_controller_command cmd;
    crane_control_request req;
    crane_control_response resp;
    crane_status st;
    bool got = false;
    uint64_t before;

    CHECK(argc == 2, "usage: api_test INSTANCE");
    inst = argv[1];

    /* Errors name what was wrong; the out-pointer is NULL after a failure. */
    st = crane_connect("no-plant-here", NULL, 100, &bogus);
    CHECK(st == CRANE_STATUS_PLANT_NOT_RUNNING, "a missing plant is PLANT_NOT_RUNNING");
    CHECK(bogus == NULL, "out-pointer cleared on failure");
    CHECK(strstr(crane_last_error_message(), "no-plant-here") != NULL, "message names it");
    CHECK(strcmp(crane_status_name(st), "CRANE_STATUS_PLANT_NOT_RUNNING") == 0, "name");
    CHECK(strcmp(crane_status_name(12345), "unknown status") == 0, "unknown code");
    st = crane_connect("bad name", NULL, 100, &bogus);
    CHECK(st == CRANE_STATUS_INVALID_ARGUMENT, "an invalid name");
    CHECK(strstr(crane_last_error_message(), "invalid") != NULL, "says invalid");
    CHECK(crane_connect(NULL, NULL, 100, &bogus) == CRANE_STATUS_INVALID_ARGUMENT, "NULL name");
    CHECK(crane_connect(inst, NULL, 100, NULL) == CRANE_STATUS_INVALID_ARGUMENT, "NULL out");
    CHECK(strstr(crane_last_error_message(), "NULL") != NULL, "says NULL");
    CHECK(crane_receive(NULL, 1, &s) == CRANE_STATUS_INVALID_ARGUMENT, "NULL connection");
    crane_disconnect(NULL);
    crane_control_disconnect(NULL);

    /* An observer reads, and cannot send. */
    st = crane_connect_observer(inst, NULL, 60000, &obs);
    CHECK(st == CRANE_STATUS_OK, "observer connects");
    CHECK(crane_info(obs, &info) == CRANE_STATUS_OK, "info");
    CHECK(info.protocol_version == CRANE_PROTOCOL_VERSION, "protocol version");
    CHECK(info.clock_mode == CRANE_CLOCK_MODE_REALTIME, "realtime plant");
    CHECK(info.control_period_s > 0.0 && info.slewing.pole_pairs > 0, "parameters");
    CHECK(crane_receive(obs, 5000, &s) == CRANE_STATUS_OK, "a state");
    memset(&cmd, 0, sizeof cmd);
    cmd.answers_period = s.period_index;
    CHECK(crane_send(obs, &cmd) == CRANE_STATUS_NOT_A_CONTROLLER, "observer send refused");

    /* The controller: send commands answering states. */
    CHECK(crane_connect(inst, NULL, 5000, &ctl) == CRANE_STATUS_OK, "controller connects");
    CHECK(crane_try_receive(ctl, &s, &got) == CRANE_STATUS_OK, "try_receive");
    CHECK(crane_receive(ctl, 5000, &s) == CRANE_STATUS_OK, "controller state");
    cmd.answers_period = s.period_index;
    CHECK(crane_send(ctl, &cmd) == CRANE_STATUS_OK, "send");

    /* The control service. */
    CHECK(crane_control_connect("no-plant-here", NULL, &control) ==
              CRANE_STATUS_PLANT_NOT_RUNNING,
          "control of a missing plant");
    CHECK(control == NULL, "control out-pointer cleared");
    CHECK(crane_control_connect(inst, NULL, &control) == CRANE_STATUS_OK, "control connects");
    CHECK(crane_control_pause(control, 5000, &resp) == CRANE_STATUS_OK, "pause");
    CHECK(resp.status == CRANE_CONTROL_STATUS_ACCEPTED, "pause accepted");
    CHECK(wait_flags(obs, CRANE_PLANT_FLAGS_PAUSED, CRANE_PLANT_FLAGS_PAUSED, 100000, &s),
          "a paused state");
    before = s.step_index;
    CHECK(wait_flags(obs, CRANE_PLANT_FLAGS_PAUSED, CRANE_PLANT_FLAGS_PAUSED, 3, &s) &&
              s.step_index == before,
          "time stands still while paused");

    memset(&req, 0, sizeof req);
    req.kind = CRANE_CONTROL_KIND_PHASE_LOSS;
    req.drive = 7;
    req.at_sim_time_s = -1.0;
    req.value1 = 1.0;
    st = crane_control_send(control, &req, 5000, &resp);
    CHECK(st == CRANE_STATUS_REFUSED, "a bad drive is refused");
    CHECK(resp.status == CRANE_CONTROL_STATUS_BAD_DRIVE, "with the plant's status");
    CHECK(strstr(crane_last_error_message(), "refused") != NULL, "message says refused");
    req.kind = CRANE_CONTROL_KIND_LOAD_MASS;
    req.drive = 0;
    req.value1 = NAN;
    CHECK(crane_control_send(control, &req, 5000, &resp) == CRANE_STATUS_REFUSED &&
              resp.status == CRANE_CONTROL_STATUS_BAD_VALUE,
          "a NaN mass is refused");

    CHECK(crane_control_resume(control, 5000, &resp) == CRANE_STATUS_OK, "resume");
    CHECK(wait_flags(obs, CRANE_PLANT_FLAGS_PAUSED, 0, 100000, &s), "running again");
    CHECK(wait_flags(obs, 0, 0, 50, &s) && s.step_index > before, "time advances again");
    before = s.period_index;
    CHECK(crane_control_reset(control, 5000, NULL) == CRANE_STATUS_OK, "reset");
    {
        int k, back = 0;
        for (k = 0; k < 100000 && !back; ++k) {
            CHECK(crane_receive(obs, 5000, &s) == CRANE_STATUS_OK, "states after reset");
            back = s.period_index < before;
        }
        CHECK(back, "the period index went back after the reset");
    }

    crane_control_disconnect(control);
    crane_disconnect(ctl);
    crane_disconnect(obs);
    printf("api test passed\n");
    return 0;
}
