/* See controller.h. Every expression follows the Rust original operation for operation, so
 * that the same inputs give the same bits. */
#include "controller.h"

#include <math.h>
#include <string.h>

/* The f64 constants of Rust's std::f64::consts. */
#define PI_ 3.14159265358979323846
#define TAU_ 6.28318530717958647692

static double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* Rust's f64::signum: +1 for +0.0, -1 for -0.0. */
static double signum(double x) { return copysign(1.0, x); }

static double ramp_step(ramp *r, double target, double dt) {
    double max_step = fabs(r->rate) * dt;
    r->value += clamp(target - r->value, -max_step, max_step);
    return r->value;
}

static double pi_step(pi *p, double e, double dt, double feedforward) {
    double candidate = p->integral + p->ki * e * dt;
    double unlimited = p->kp * e + candidate + feedforward;
    double out = clamp(unlimited, p->min, p->max);
    int leaves_limit = (unlimited > p->max && e < 0.0) || (unlimited < p->min && e > 0.0);
    if (unlimited == out || leaves_limit) {
        p->integral = candidate;
    }
    return out;
}

static void vf_drive_init(vf_drive *d, const vf_settings *s, const crane_drive_info *info,
                          double period_s) {
    double rate = s->rated_frequency_hz / fmax(s->ramp_time_s, 1e-3);
    memset(d, 0, sizeof *d);
    d->s = *s;
    d->pole_pairs = (double)info->pole_pairs;
    d->period_s = period_s;
    d->frequency.rate = rate;
    d->slip.ki = 0.5 * (double)info->pole_pairs / TAU_;
    d->slip.min = -s->max_slip_hz;
    d->slip.max = s->max_slip_hz;
}

static crane_drive_command enabled(double u_alpha_v, double u_beta_v) {
    crane_drive_command c;
    memset(&c, 0, sizeof c);
    c.u_alpha_v = u_alpha_v;
    c.u_beta_v = u_beta_v;
    c.mode = CRANE_COMMAND_MODE_ALPHA_BETA_HOLD; /* the inverter holds (u_alpha, u_beta) */
    c.flags = CRANE_DRIVE_FLAGS_ENABLE;
    return c;
}

static crane_drive_command vf_drive_step(vf_drive *d, const crane_drive_state *m) {
    double target_f = d->pole_pairs * d->s.target_speed_rad_s / TAU_;
    double f_ramp = ramp_step(&d->frequency, target_f, d->period_s);
    double trim, f, ratio, u;
    crane_drive_command cmd;
    /* Slip compensation once the ramp has arrived. */
    if (fabs(f_ramp - target_f) < 1e-9 && d->s.max_slip_hz > 0.0) {
        double err = d->s.target_speed_rad_s - m->encoder_speed_rad_s;
        trim = pi_step(&d->slip, err, d->period_s, 0.0);
    } else {
        trim = d->slip.integral;
    }
    f = f_ramp + trim * signum(f_ramp);
    ratio = fmin(fabs(f) / d->s.rated_frequency_hz, 1.0);
    u = d->s.boost_v + (d->s.rated_voltage_v - d->s.boost_v) * ratio;
    cmd = enabled(u * cos(d->angle_rad), u * sin(d->angle_rad));
    d->angle_rad = fmod(d->angle_rad + 2.0 * PI_ * f * d->period_s, TAU_);
    return cmd;
}

/* The plant's grid as a voltage source: a rotating phasor of phase peak sqrt(2/3)·U_line at
 * the drive's phase sequence, phase 0 at t = 0, which the plant rotates continuously inside the
 * period (the expressions of docs/protocol.md 8.13, in their order). */
static crane_drive_command dol(const controller *c, double t_s, double direction) {
    crane_drive_command cmd;
    double amplitude = c->dol_line_voltage_v * sqrt(2.0 / 3.0);
    double omega = 2.0 * PI_ * c->dol_frequency_hz;
    double speed = direction * omega;
    memset(&cmd, 0, sizeof cmd);
    cmd.mode = CRANE_COMMAND_MODE_ROTATING_PHASOR;
    cmd.flags = CRANE_DRIVE_FLAGS_ENABLE;
    cmd.phasor_amplitude_v = amplitude;
    cmd.phasor_angle_rad = speed * t_s;
    cmd.phasor_speed_rad_s = speed;
    return cmd;
}

static void stats_update(drive_stats *st, const crane_drive_state *d) {
    st->peak_current_a = fmax(st->peak_current_a, hypot(d->i_alpha_a, d->i_beta_a));
    st->final_speed_rad_s = d->encoder_speed_rad_s;
    st->status = d->status;
    st->fault = d->fault;
    st->tripped |= st->ran && d->fault != CRANE_FAULT_NONE;
    st->ran |= d->status == CRANE_STATUS_RUNNING;
}

void controller_defaults(controller *c) {
    int k;
    memset(c, 0, sizeof *c);
    c->mode = MODE_VF;
    for (k = 0; k < 2; ++k) {
        c->vf[k].target_speed_rad_s = 95.0;
        c->vf[k].boost_v = 25.0;
        c->vf[k].rated_voltage_v = 380.0 * sqrt(2.0 / 3.0);
        c->vf[k].rated_frequency_hz = 50.0;
        c->vf[k].max_slip_hz = 5.0;
    }
    c->vf[0].ramp_time_s = 8.0;
    c->vf[1].ramp_time_s = 3.0;
}

void controller_init(controller *c, const crane_plant_info *info) {
    c->dol_line_voltage_v = info->grid_line_voltage_v;
    c->dol_frequency_hz = info->grid_frequency_hz;
    c->dol_direction[0] = info->slewing.grid_direction;
    c->dol_direction[1] = info->derricking.grid_direction;
    vf_drive_init(&c->drives[0], &c->vf[0], &info->slewing, info->control_period_s);
    vf_drive_init(&c->drives[1], &c->vf[1], &info->derricking, info->control_period_s);
}

void controller_step(controller *c, const crane_plant_state *s, crane_controller_command *cmd) {
    stats_update(&c->stats[0], &s->slewing);
    stats_update(&c->stats[1], &s->derricking);
    c->last = *s;
    c->periods += 1;
    if (c->mode == MODE_DOL) {
        cmd->slewing = dol(c, s->sim_time_s, c->dol_direction[0]);
        cmd->derricking = dol(c, s->sim_time_s, c->dol_direction[1]);
    } else {
        cmd->slewing = vf_drive_step(&c->drives[0], &s->slewing);
        cmd->derricking = vf_drive_step(&c->drives[1], &s->derricking);
    }
}

static void print_drive(const drive_stats *d, FILE *out) {
    fprintf(out,
            "{\"peak_current_a\":%.17g,\"final_speed_rad_s\":%.17g,\"status\":%u,\"fault\":%u,"
            "\"tripped\":%s}",
            d->peak_current_a, d->final_speed_rad_s, (unsigned)d->status, (unsigned)d->fault,
            d->tripped ? "true" : "false");
}

void controller_print_json(const controller *c, const char *stop_reason, FILE *out) {
    fprintf(out,
            "{\"mode\":\"%s\",\"stop_reason\":\"%s\",\"periods\":%llu,\"last_period\":%llu,"
            "\"sim_time_s\":%.17g,\"slewing\":",
            c->mode == MODE_DOL ? "dol" : "vf", stop_reason, (unsigned long long)c->periods,
            (unsigned long long)c->last.period_index, c->last.sim_time_s);
    print_drive(&c->stats[0], out);
    fputs(",\"derricking\":", out);
    print_drive(&c->stats[1], out);
    fputs("}\n", out);
}
