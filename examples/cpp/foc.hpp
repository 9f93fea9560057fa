// Indirect rotor-flux-oriented vector control of one drive (a port of examples/src/foc.rs,
// operation for operation): flux angle from the encoder plus the integrated slip, current
// loops in d/q with decoupling and a circular voltage limit, flux and speed loops.
#ifndef CRANE_EXAMPLE_FOC_HPP
#define CRANE_EXAMPLE_FOC_HPP

#include <limits>

#include "crane_hil.h"

struct foc_settings {
    double flux_wb = 0.85;                     // rotor flux reference
    double current_limit_a = 45.0;             // peak stator current
    double torque_limit_nm = 100.0;
    double current_bandwidth_rad_s = 2000.0;
    double speed_bandwidth_rad_s = 15.0;
    double speed_ramp_rad_s2 = 30.0;           // speed reference ramp (infinity: steps)
    double speed_filter_s = 2e-3;              // encoder speed filter time constant
    double magnetise_s = 0.25;                 // flux build-up before the speed loop
};

// PI with output limits and conditional-integration anti-windup.
struct pi_controller {
    double kp = 0, ki = 0, min = 0, max = 0, integral = 0;
    pi_controller() = default;
    pi_controller(double kp_, double ki_, double limit) : kp(kp_), ki(ki_), min(-limit), max(limit) {}
    double step(double e, double dt, double feedforward);
};

class foc_drive {
public:
    foc_drive() = default;
    foc_drive(const foc_settings &s, const crane_drive_info &info, double period_s);
    crane_drive_command step(const crane_drive_state &d, double target_speed_rad_s);

private:
    foc_settings s_;
    double p_ = 0, r2_ = 0, l2_ = 0, l12_ = 0, sigma_l1_ = 0, period_s_ = 0;
    pi_controller id_pi_, iq_pi_, flux_pi_, speed_pi_;
    double speed_ref_rate_ = 0, speed_ref_ = 0;
    double flux_est_ = 0, slip_angle_ = 0, speed_filtered_ = 0, time_s_ = 0;
};

#endif
