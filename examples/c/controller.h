/* The C example controller: V/f control of both drives (frequency ramp, low-speed voltage
 * boost, slip compensation: a port of examples/src/vf.rs) or direct-on-line grid voltage (the
 * paper's start, which reproduces `crane-plant simulate` bit for bit in lockstep). Plain C99,
 * no allocation, no I/O in the step: the code a drive's firmware would run. */
#ifndef CRANE_EXAMPLE_CONTROLLER_H
#define CRANE_EXAMPLE_CONTROLLER_H

#include <stdint.h>
#include <stdio.h>

#include "crane_hil.h"

/* What the controller applies. */
typedef enum { MODE_VF, MODE_DOL } controller_mode;

/* Settings of one V/f drive (units in the names). */
typedef struct {
    double target_speed_rad_s;  /* motor speed target (mechanical; negative reverses) */
    double ramp_time_s;         /* frequency ramp from 0 to the rated frequency */
    double boost_v;             /* voltage amplitude at 0 Hz */
    double rated_voltage_v;     /* phase voltage amplitude at the rated frequency */
    double rated_frequency_hz;
    double max_slip_hz;         /* largest slip compensation; 0 disables it */
} vf_settings;

/* A value following its target at a bounded rate. */
typedef struct {
    double rate;
    double value;
} ramp;

/* PI with output limits and conditional-integration anti-windup. */
typedef struct {
    double kp, ki, min, max, integral;
} pi;

/* One drive under V/f control. */
typedef struct {
    vf_settings s;
    double pole_pairs;
    double period_s;
    ramp frequency;
    pi slip;
    double angle_rad;
} vf_drive;

/* Peaks and final figures of one drive over the run. */
typedef struct {
    double peak_current_a;
    double final_speed_rad_s;
    uint32_t status;
    uint32_t fault;
    int ran;
    int tripped; /* left RUNNING with a fault after having run */
} drive_stats;

/* The whole controller: settings, state of both drives and the run's figures. */
typedef struct {
    controller_mode mode;
    vf_settings vf[2];        /* slewing, derricking */
    vf_drive drives[2];
    double dol_line_voltage_v; /* the plant's grid: line voltage, rms */
    double dol_frequency_hz;   /* grid frequency */
    double dol_direction[2];   /* phase sequence +1 / -1 of each drive's supply */
    drive_stats stats[2];
    crane_plant_state last;
    uint64_t periods;
} controller;

/* Defaults: V/f, both drives to 95 rad/s, slewing ramp 8 s, derricking ramp 3 s, boost 25 V.
 * DOL takes the grid (voltage, frequency, phase sequences) from the plant information. */
void controller_defaults(controller *c);

/* (Re)start with the plant's parameters: called at connect and after a plant reset. */
void controller_init(controller *c, const crane_plant_info *info);

/* The command answering one state (fills both drives; `answers_period` is the caller's). */
void controller_step(controller *c, const crane_plant_state *s, crane_controller_command *cmd);

/* The run's figures as one JSON line. */
void controller_print_json(const controller *c, const char *stop_reason, FILE *out);

#endif
