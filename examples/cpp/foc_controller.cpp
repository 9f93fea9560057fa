// Vector control of both drives in C++17 over the RAII wrapper (crane_hil.hpp): connect,
// then receive a state, compute, send, until the plant's final state, a limit or Ctrl-C.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>

#include "crane_hil.hpp"
#include "foc.hpp"

namespace {

volatile std::sig_atomic_t stop_requested = 0;

void on_signal(int) { stop_requested = 1; }

struct options {
    std::string instance = "default";
    double until_sim_time_s = 0.0;  // 0: no limit
    double slewing_speed_rad_s = 95.0;
    double derricking_speed_rad_s = 95.0;
    double slewing_ramp_rad_s2 = 8.0;
    double derricking_ramp_rad_s2 = 30.0;
    double slewing_bandwidth_rad_s = 3.0;
    double derricking_bandwidth_rad_s = 15.0;
    bool json = false;
};

const char *const usage =
    "usage: crane-cpp-foc [--instance NAME] [--until S] [--slewing-speed RAD_S]\n"
    "       [--derricking-speed RAD_S] [--slewing-ramp RAD_S2] [--ramp RAD_S2]\n"
    "       [--slewing-bandwidth RAD_S] [--derricking-bandwidth RAD_S] [--json]\n";

bool parse(int argc, char **argv, options &o) {
    for (int i = 1; i < argc; ++i) {
        std::string opt = argv[i];
        if (opt == "--json") {
            o.json = true;
            continue;
        }
        if (opt == "--help" || i + 1 >= argc) {
            std::cout << usage;
            return false;
        }
        std::string val = argv[++i];
        if (opt == "--instance") {
            o.instance = val;
            continue;
        }
        char *end = nullptr;
        double v = std::strtod(val.c_str(), &end);
        if (end == val.c_str() || *end != '\0') {
            std::cerr << "error: " << opt << " expects a number, got \"" << val << "\"\n";
            return false;
        }
        if (opt == "--until") o.until_sim_time_s = v;
        else if (opt == "--slewing-speed") o.slewing_speed_rad_s = v;
        else if (opt == "--derricking-speed") o.derricking_speed_rad_s = v;
        else if (opt == "--slewing-ramp") o.slewing_ramp_rad_s2 = v;
        else if (opt == "--ramp") o.derricking_ramp_rad_s2 = v;
        else if (opt == "--slewing-bandwidth") o.slewing_bandwidth_rad_s = v;
        else if (opt == "--derricking-bandwidth") o.derricking_bandwidth_rad_s = v;
        else {
            std::cerr << "error: unknown option " << opt << "\n" << usage;
            return false;
        }
    }
    return true;
}

foc_settings settings(double bandwidth, double ramp) {
    foc_settings s;
    s.speed_bandwidth_rad_s = bandwidth;
    s.speed_ramp_rad_s2 = ramp > 0.0 ? ramp : std::numeric_limits<double>::infinity();
    return s;
}

void print_drive(const char *name, const crane_drive_state &d, bool tripped) {
    std::printf("\"%s\":{\"final_speed_rad_s\":%.17g,\"status\":%u,\"fault\":%u,\"tripped\":%s}",
                name, d.encoder_speed_rad_s, static_cast<unsigned>(d.status),
                static_cast<unsigned>(d.fault), tripped ? "true" : "false");
}

} // namespace

int main(int argc, char **argv) {
    options o;
    if (!parse(argc, argv, o)) {
        return 2;
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    try {
        crane::connection plant(o.instance, crane::milliseconds(5000));
        const crane_plant_info &info = plant.info();
        auto fresh = [&] {
            return std::make_pair(
                foc_drive(settings(o.slewing_bandwidth_rad_s, o.slewing_ramp_rad_s2), info.slewing,
                          info.control_period_s),
                foc_drive(settings(o.derricking_bandwidth_rad_s, o.derricking_ramp_rad_s2),
                          info.derricking, info.control_period_s));
        };
        auto drives = fresh();
        crane_plant_state last{};
        unsigned long long periods = 0;
        bool ran[2] = {false, false}, tripped[2] = {false, false};
        const char *reason = "interrupted";
        for (;;) {
            crane_plant_state s = plant.receive(crane::milliseconds(2000));
            if (s.plant_flags & CRANE_PLANT_FLAGS_FINAL) {
                reason = "plant-stopped";
                break;
            }
            if (s.plant_flags & CRANE_PLANT_FLAGS_PAUSED) {
                if (stop_requested) break;
                continue;
            }
            if (periods > 0 && s.period_index < last.period_index) {
                drives = fresh(); // the plant was reset
            }
            crane_controller_command cmd{};
            cmd.answers_period = s.period_index;
            bool limit = o.until_sim_time_s > 0.0 && s.sim_time_s >= o.until_sim_time_s;
            if (limit || stop_requested) {
                reason = limit ? "limit" : "interrupted";
                plant.send(cmd); // both drives disabled
                break;
            }
            const crane_drive_state *d[2] = {&s.slewing, &s.derricking};
            for (int k = 0; k < 2; ++k) {
                tripped[k] = tripped[k] || (ran[k] && d[k]->fault != CRANE_FAULT_NONE);
                ran[k] = ran[k] || d[k]->status == CRANE_STATUS_RUNNING;
            }
            cmd.slewing = drives.first.step(s.slewing, o.slewing_speed_rad_s);
            cmd.derricking = drives.second.step(s.derricking, o.derricking_speed_rad_s);
            plant.send(cmd);
            last = s;
            ++periods;
        }
        if (o.json) {
            std::printf("{\"stop_reason\":\"%s\",\"periods\":%llu,\"sim_time_s\":%.17g,", reason,
                        periods, last.sim_time_s);
            print_drive("slewing", last.slewing, tripped[0]);
            std::printf(",");
            print_drive("derricking", last.derricking, tripped[1]);
            std::printf("}\n");
        } else {
            std::fprintf(stderr, "%s after %llu periods\n", reason, periods);
        }
    } catch (const crane::error &e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
    }
    return 0;
}
