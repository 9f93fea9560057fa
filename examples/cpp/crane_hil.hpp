// A small RAII wrapper over the C API of libcrane_hil (crane_hil.h) for C++17: connections and
// control clients are move-only objects closed by their destructors, failures are exceptions
// carrying the status code and the SDK's message. The payloads stay the wire structs.
#ifndef CRANE_HIL_HPP
#define CRANE_HIL_HPP

#include <chrono>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "crane_hil.h"

namespace crane {

using std::chrono::milliseconds;

// A failed crane_* call: its status code and what the SDK said.
class error : public std::runtime_error {
public:
    error(const std::string &what, crane_status status)
        : std::runtime_error(what + ": " + crane_status_name(status) + ": " +
                             crane_last_error_message()),
          status_(status) {}
    crane_status status() const noexcept { return status_; }

private:
    crane_status status_;
};

inline void check(crane_status st, const char *what) {
    if (st != CRANE_STATUS_OK) {
        throw error(what, st);
    }
}

inline uint32_t to_ms(milliseconds t) { return static_cast<uint32_t>(t.count()); }

// Move-only owner of a C handle, freed by `Free` when it goes out of scope.
template <typename T, void (*Free)(T *)> class handle {
public:
    handle() = default;
    explicit handle(T *p) : p_(p) {}
    handle(handle &&o) noexcept : p_(std::exchange(o.p_, nullptr)) {}
    handle &operator=(handle &&o) noexcept {
        if (this != &o) {
            reset();
            p_ = std::exchange(o.p_, nullptr);
        }
        return *this;
    }
    handle(const handle &) = delete;
    handle &operator=(const handle &) = delete;
    ~handle() { reset(); }
    void reset() {
        if (p_ != nullptr) {
            Free(std::exchange(p_, nullptr));
        }
    }
    T *get() const noexcept { return p_; }

private:
    T *p_ = nullptr;
};

// A connection to a plant instance: the controller (or an observer).
class connection {
public:
    enum class role { controller, observer };

    connection(const std::string &instance, milliseconds timeout, role r = role::controller,
               const char *root_path = nullptr) {
        crane_connection *c = nullptr;
        auto connect = r == role::controller ? crane_connect : crane_connect_observer;
        check(connect(instance.c_str(), root_path, to_ms(timeout), &c), "connect");
        conn_ = handle<crane_connection, crane_disconnect>(c);
        check(crane_info(conn_.get(), &info_), "plant info");
    }

    const crane_plant_info &info() const noexcept { return info_; }

    // The next state, waiting up to `timeout` (throws crane::error with
    // CRANE_STATUS_TIMEOUT when the plant is gone).
    crane_plant_state receive(milliseconds timeout) const {
        crane_plant_state s;
        check(crane_receive(conn_.get(), to_ms(timeout), &s), "receive");
        return s;
    }

    // The newest state not yet received, if any, without waiting.
    std::optional<crane_plant_state> try_receive() const {
        crane_plant_state s;
        bool got = false;
        check(crane_try_receive(conn_.get(), &s, &got), "try_receive");
        return got ? std::optional<crane_plant_state>(s) : std::nullopt;
    }

    void send(const crane_controller_command &cmd) const {
        check(crane_send(conn_.get(), &cmd), "send");
    }

private:
    handle<crane_connection, crane_disconnect> conn_;
    crane_plant_info info_{};
};

// A client of the plant's control service.
class control {
public:
    explicit control(const std::string &instance, const char *root_path = nullptr) {
        crane_control *c = nullptr;
        check(crane_control_connect(instance.c_str(), root_path, &c), "control connect");
        ctl_ = handle<crane_control, crane_control_disconnect>(c);
    }

    // Send a request; a refusal throws crane::error (CRANE_STATUS_REFUSED).
    crane_control_response request(const crane_control_request &r,
                                   milliseconds timeout = milliseconds(2000)) const {
        crane_control_response resp{};
        check(crane_control_send(ctl_.get(), &r, to_ms(timeout), &resp), "control request");
        return resp;
    }
    void pause() const { check(crane_control_pause(ctl_.get(), 2000, nullptr), "pause"); }
    void resume() const { check(crane_control_resume(ctl_.get(), 2000, nullptr), "resume"); }
    void reset() const { check(crane_control_reset(ctl_.get(), 2000, nullptr), "reset"); }

private:
    handle<crane_control, crane_control_disconnect> ctl_;
};

} // namespace crane

#endif
