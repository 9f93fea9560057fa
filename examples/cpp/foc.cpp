#include "foc.hpp"

#include <algorithm>
#include <cmath>

namespace {

double clamp(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

// Amplitude-invariant Park transform and its inverse (as controller-sdk/src/blocks).
void park(double a, double b, double theta, double &d, double &q) {
    double s = std::sin(theta), c = std::cos(theta);
    d = c * a + s * b;
    q = -s * a + c * b;
}

void inverse_park(double d, double q, double theta, double &a, double &b) {
    double s = std::sin(theta), c = std::cos(theta);
    a = c * d - s * q;
    b = s * d + c * q;
}

} // namespace

double pi_controller::step(double e, double dt, double feedforward) {
    double candidate = integral + ki * e * dt;
    double unlimited = kp * e + candidate + feedforward;
    double out = clamp(unlimited, min, max);
    bool leaves_limit = (unlimited > max && e < 0.0) || (unlimited < min && e > 0.0);
    if (unlimited == out || leaves_limit) {
        integral = candidate;
    }
    return out;
}

foc_drive::foc_drive(const foc_settings &s, const crane_drive_info &info, double period_s)
    : s_(s), period_s_(period_s) {
    l12_ = info.mutual_inductance_h;
    double l1 = info.stator_leakage_inductance_h + l12_;
    l2_ = info.rotor_leakage_inductance_h + l12_;
    sigma_l1_ = l1 - l12_ * l12_ / l2_;
    double r1 = info.stator_resistance_ohm;
    r2_ = info.rotor_resistance_ohm;
    double ratio = l12_ / l2_;
    double r_eq = r1 + r2_ * (ratio * ratio);
    double wc = s.current_bandwidth_rad_s;
    double ulim = info.voltage_limit_v;
    double tau_r = l2_ / r2_;
    double flux_kp = 2.0 / l12_;
    double flux_ki = flux_kp / tau_r;
    double j = info.reduced_inertia_kgm2;
    double ws = s.speed_bandwidth_rad_s;
    p_ = static_cast<double>(info.pole_pairs);
    id_pi_ = pi_controller(wc * sigma_l1_, wc * r_eq, ulim);
    iq_pi_ = pi_controller(wc * sigma_l1_, wc * r_eq, ulim);
    flux_pi_ = pi_controller(flux_kp, flux_ki, s.current_limit_a);
    speed_pi_ = pi_controller(j * ws, j * ws * ws / 4.0, s.torque_limit_nm);
    speed_ref_rate_ = s.speed_ramp_rad_s2;
}

crane_drive_command foc_drive::step(const crane_drive_state &d, double target_speed) {
    double dt = period_s_;
    time_s_ += dt;
    double a = dt / (s_.speed_filter_s + dt);
    speed_filtered_ += a * (d.encoder_speed_rad_s - speed_filtered_);
    double theta = p_ * d.encoder_angle_rad + slip_angle_;
    double id, iq;
    park(d.i_alpha_a, d.i_beta_a, theta, id, iq);

    // Flux model and loop.
    flux_est_ += dt * r2_ / l2_ * (l12_ * id - flux_est_);
    double id_ref = flux_pi_.step(s_.flux_wb - flux_est_, dt, s_.flux_wb / l12_);

    // Speed loop (after magnetising) -> torque -> i_q within the current limit.
    double kt = 1.5 * p_ * l12_ / l2_ * std::fmax(flux_est_, 0.05 * s_.flux_wb);
    double iq_max =
        std::sqrt(std::fmax(s_.current_limit_a * s_.current_limit_a - id_ref * id_ref, 0.0));
    double torque_limit = std::fmin(s_.torque_limit_nm, kt * iq_max);
    speed_pi_.min = -torque_limit;
    speed_pi_.max = torque_limit;
    double torque;
    if (time_s_ < s_.magnetise_s) {
        speed_ref_ = speed_filtered_;
        speed_pi_.integral = 0.0;
        torque = 0.0;
    } else {
        double max_step = std::fabs(speed_ref_rate_) * dt;
        speed_ref_ += clamp(target_speed - speed_ref_, -max_step, max_step);
        torque = speed_pi_.step(speed_ref_ - speed_filtered_, dt, 0.0);
    }
    double iq_ref = torque / kt;

    // Slip and synchronous frequency of the flux frame.
    double w_slip = l12_ * r2_ / l2_ * iq_ref / std::fmax(flux_est_, 0.05 * s_.flux_wb);
    double w_e = p_ * speed_filtered_ + w_slip;

    // Current loops with decoupling, circular voltage limit (d first) of the measured DC-link
    // voltage: u_dc/sqrt(3), less one part in 1e9 (as the Rust example's voltage_limit).
    double ff_d = -w_e * sigma_l1_ * iq;
    double ff_q = w_e * sigma_l1_ * id + w_e * l12_ / l2_ * flux_est_;
    double ulim = std::fmax(d.dc_link_voltage_v, 0.0) * (1.0 - 1e-9) / std::sqrt(3.0);
    id_pi_.min = -ulim;
    id_pi_.max = ulim;
    double ud = id_pi_.step(id_ref - id, dt, ff_d);
    double uq_max = std::sqrt(std::fmax(ulim * ulim - ud * ud, 0.0));
    iq_pi_.min = -uq_max;
    iq_pi_.max = uq_max;
    double uq = iq_pi_.step(iq_ref - iq, dt, ff_q);

    // Applied at the middle of the period: the frame turns by w_e*T while it is held.
    crane_drive_command cmd{};
    inverse_park(ud, uq, theta + 0.5 * w_e * dt, cmd.u_alpha_v, cmd.u_beta_v);
    cmd.mode = CRANE_COMMAND_MODE_ALPHA_BETA_HOLD;
    cmd.flags = CRANE_DRIVE_FLAGS_ENABLE;
    slip_angle_ += w_slip * dt;
    return cmd;
}
