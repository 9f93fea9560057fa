//! The C functions: the only module of this crate with `unsafe` (raw pointers from C, calls
//! into C). Each checks its pointers, converts strings, calls the safe code of the other
//! modules inside `catch_unwind`, and returns a [`CraneStatus`].
#![allow(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]

use crate::handles::{self, millis, CraneConnection, CraneControl};
use crate::runner::{self, CraneControlStep, CraneRunOptions, CraneRunSummary, InitFn, StepFn};
use crate::status::{self, CraneStatus, Failure};
use crane_controller_sdk::connection::Role;
use crane_controller_sdk::wire::{
    ControlRequest, ControlResponse, ControllerCommand, PlantInfo, PlantState,
};
use std::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

/// Run `f`, turning a failure into its code (message recorded) and a panic into
/// `CRANE_STATUS_PANIC`: no unwinding crosses into C.
fn guard(f: impl FnOnce() -> Result<(), Failure>) -> CraneStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => status::status_of(result),
        Err(payload) => status::record(Failure::new(
            CraneStatus::Panic,
            status::panic_message(payload.as_ref()),
        )),
    }
}

fn null(what: &str) -> Failure {
    Failure::new(CraneStatus::InvalidArgument, format!("{what} is NULL"))
}

/// A NUL-terminated UTF-8 string from C; `None` for NULL.
///
/// # Safety
/// `p` is NULL or points to a NUL-terminated string that outlives `'a`.
unsafe fn opt_str<'a>(p: *const c_char, what: &str) -> Result<Option<&'a str>, Failure> {
    if p.is_null() {
        return Ok(None);
    }
    // SAFETY: not NULL, and by this function's contract NUL-terminated and alive for 'a.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str().map(Some).map_err(|_| {
        Failure::new(
            CraneStatus::InvalidArgument,
            format!("{what} is not valid UTF-8: {}", s.to_string_lossy()),
        )
    })
}

/// A shared reference from a C pointer.
///
/// # Safety
/// `p` is NULL or points to a valid, initialised `T` not written during `'a`.
unsafe fn input<'a, T>(p: *const T, what: &str) -> Result<&'a T, Failure> {
    // SAFETY: by this function's contract.
    unsafe { p.as_ref() }.ok_or_else(|| null(what))
}

/// An exclusive reference from a C out-pointer.
///
/// # Safety
/// `p` is NULL or points to writable memory for one `T` (initialised: every `T` here is plain
/// old data), used by nobody else during `'a`.
unsafe fn output<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, Failure> {
    // SAFETY: by this function's contract.
    unsafe { p.as_mut() }.ok_or_else(|| null(what))
}

/// Call the C step of `crane_run`.
pub(crate) fn call_step(
    step: StepFn,
    state: &PlantState,
    command: &mut ControllerCommand,
    ctx: *mut c_void,
) {
    // SAFETY: both pointers come from references alive for the call; `crane_run`'s contract
    // makes the step use them only during the call and `ctx` the user's own pointer.
    unsafe { step(state, command, ctx) }
}

/// Call the C init of `crane_run`.
pub(crate) fn call_init(init: InitFn, info: &PlantInfo, ctx: *mut c_void) {
    // SAFETY: as in `call_step`: a reference alive for the call and the user's pointer.
    unsafe { init(info, ctx) }
}

/// The name of a status code (`"CRANE_STATUS_TIMEOUT"`), or `"unknown status"`. The string
/// is static.
#[no_mangle]
pub extern "C" fn crane_status_name(status: i32) -> *const c_char {
    CraneStatus::all()
        .into_iter()
        .find(|s| *s as i32 == status)
        .map_or(c"unknown status".as_ptr(), |s| s.name().as_ptr())
}

/// What the last failing `crane_*` call of this thread said (empty before any failure). The
/// string stays valid until the next failing call on this thread; copy it to keep it.
#[no_mangle]
pub extern "C" fn crane_last_error_message() -> *const c_char {
    status::last_message()
}

/// # Safety
/// As `crane_connect`.
unsafe fn connect(
    instance: *const c_char,
    root_path: *const c_char,
    timeout_ms: u32,
    out: *mut *mut CraneConnection,
    role: Role,
) -> CraneStatus {
    guard(|| {
        // SAFETY: the caller passes a valid out-pointer or NULL.
        let out = unsafe { output(out, "the connection out-pointer") }?;
        *out = std::ptr::null_mut();
        // SAFETY: the caller passes NUL-terminated strings (or NULL).
        let name = handles::instance_name(unsafe { opt_str(instance, "the instance name") }?)?;
        // SAFETY: as above.
        let root = unsafe { opt_str(root_path, "the root path") }?.map(Path::new);
        let conn = CraneConnection::connect(name, root, millis(timeout_ms), role)?;
        *out = Box::into_raw(Box::new(conn));
        Ok(())
    })
}

/// Connect to plant instance `instance` as its controller, waiting up to `timeout_ms` for a
/// plant that is not (yet) running. `root_path` NULL means the default root directory. On
/// success `*out` is the connection (free it with `crane_disconnect`); on failure it is NULL.
/// A second controller of an instance gets `CRANE_STATUS_ALREADY_CONTROLLED`.
///
/// # Safety
/// `instance` and `root_path` are NULL or NUL-terminated strings; `out` points to writable
/// memory for one pointer.
#[no_mangle]
pub unsafe extern "C" fn crane_connect(
    instance: *const c_char,
    root_path: *const c_char,
    timeout_ms: u32,
    out: *mut *mut CraneConnection,
) -> CraneStatus {
    // SAFETY: the same contract as this function's.
    unsafe { connect(instance, root_path, timeout_ms, out, Role::Controller) }
}

/// Like `crane_connect`, as a read-only observer (receives states, cannot send; any number of
/// observers up to the instance's reader limit).
///
/// # Safety
/// As `crane_connect`.
#[no_mangle]
pub unsafe extern "C" fn crane_connect_observer(
    instance: *const c_char,
    root_path: *const c_char,
    timeout_ms: u32,
    out: *mut *mut CraneConnection,
) -> CraneStatus {
    // SAFETY: the same contract as this function's.
    unsafe { connect(instance, root_path, timeout_ms, out, Role::Observer) }
}

/// Close a connection and free it (NULL is ignored). The plant trips the drives after its
/// command timeout when no new controller connects.
///
/// # Safety
/// `conn` is NULL or a connection from `crane_connect*` not yet disconnected; it is not used
/// afterwards.
#[no_mangle]
pub unsafe extern "C" fn crane_disconnect(conn: *mut CraneConnection) {
    if conn.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: by the contract, a pointer of `Box::into_raw` in `connect`, given back once.
        drop(unsafe { Box::from_raw(conn) });
    }));
}

/// Copy the plant's information (read at connect) into `*info`.
///
/// # Safety
/// `conn` is a live connection; `info` points to writable memory for one `crane_plant_info`.
#[no_mangle]
pub unsafe extern "C" fn crane_info(
    conn: *const CraneConnection,
    info: *mut PlantInfo,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by this function's contract.
        let conn = unsafe { input(conn, "the connection") }?;
        // SAFETY: by this function's contract.
        *unsafe { output(info, "the info out-pointer") }? = *conn.inner().info();
        Ok(())
    })
}

/// Wait up to `timeout_ms` for the next state (the newest one not yet received; older ones
/// are skipped) and copy it into `*state`. Waits the instance's way: spinning, or sleeping on
/// the state event when the plant runs with `--wait event`. `CRANE_STATUS_TIMEOUT` when none
/// came: the plant has stopped, crashed or hangs.
///
/// # Safety
/// `conn` is a live connection; `state` points to writable memory for one `crane_plant_state`.
#[no_mangle]
pub unsafe extern "C" fn crane_receive(
    conn: *const CraneConnection,
    timeout_ms: u32,
    state: *mut PlantState,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by this function's contract.
        let conn = unsafe { input(conn, "the connection") }?;
        // SAFETY: by this function's contract.
        let out = unsafe { output(state, "the state out-pointer") }?;
        *out = conn.receive(millis(timeout_ms))?;
        Ok(())
    })
}

/// The newest state not yet received, without waiting: `*received` is true and `*state` the
/// state, or `*received` is false and `*state` untouched.
///
/// # Safety
/// `conn` is a live connection; `state` and `received` point to writable memory.
#[no_mangle]
pub unsafe extern "C" fn crane_try_receive(
    conn: *const CraneConnection,
    state: *mut PlantState,
    received: *mut bool,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by this function's contract.
        let conn = unsafe { input(conn, "the connection") }?;
        // SAFETY: by this function's contract.
        let out = unsafe { output(state, "the state out-pointer") }?;
        // SAFETY: by this function's contract.
        let got = unsafe { output(received, "the received out-pointer") }?;
        *got = false;
        if let Some(s) = conn.try_receive()? {
            *out = s;
            *got = true;
        }
        Ok(())
    })
}

/// Send a command; `answers_period` must echo the `period_index` of the state it answers. A
/// `send_monotonic_ns` of 0 is stamped with CLOCK_MONOTONIC.
///
/// # Safety
/// `conn` is a live connection; `command` points to an initialised `crane_controller_command`.
#[no_mangle]
pub unsafe extern "C" fn crane_send(
    conn: *const CraneConnection,
    command: *const ControllerCommand,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by this function's contract.
        let conn = unsafe { input(conn, "the connection") }?;
        // SAFETY: by this function's contract.
        conn.send(unsafe { input(command, "the command") }?)
    })
}

/// Connect to the control service of `instance` (pause, resume, reset, fault injection); `*out`
/// is the client (free it with `crane_control_disconnect`), NULL on failure.
///
/// # Safety
/// As `crane_connect`.
#[no_mangle]
pub unsafe extern "C" fn crane_control_connect(
    instance: *const c_char,
    root_path: *const c_char,
    out: *mut *mut CraneControl,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by this function's contract.
        let out = unsafe { output(out, "the control out-pointer") }?;
        *out = std::ptr::null_mut();
        // SAFETY: by this function's contract.
        let name = handles::instance_name(unsafe { opt_str(instance, "the instance name") }?)?;
        // SAFETY: by this function's contract.
        let root = unsafe { opt_str(root_path, "the root path") }?.map(Path::new);
        *out = Box::into_raw(Box::new(CraneControl::connect(name, root)?));
        Ok(())
    })
}

/// Free a control client (NULL is ignored).
///
/// # Safety
/// `control` is NULL or a client of `crane_control_connect` not yet freed, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn crane_control_disconnect(control: *mut CraneControl) {
    if control.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: by the contract, a pointer of `Box::into_raw`, given back once.
        drop(unsafe { Box::from_raw(control) });
    }));
}

/// Send a control request and wait up to `timeout_ms` for the plant's answer, copied into
/// `*response` (may be NULL). A refusal returns `CRANE_STATUS_REFUSED` with the plant's
/// `CRANE_CONTROL_STATUS_*` code in `response->status`.
///
/// # Safety
/// `control` is a live client; `request` points to an initialised request; `response` is NULL
/// or points to writable memory for one response.
#[no_mangle]
pub unsafe extern "C" fn crane_control_send(
    control: *const CraneControl,
    request: *const ControlRequest,
    timeout_ms: u32,
    response: *mut ControlResponse,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by this function's contract.
        let control = unsafe { input(control, "the control client") }?;
        // SAFETY: by this function's contract.
        let request = unsafe { input(request, "the request") }?;
        let mut answer = ControlResponse::default();
        let result = control.request(request, millis(timeout_ms), &mut answer);
        // SAFETY: by this function's contract (NULL allowed).
        if let Some(out) = unsafe { response.as_mut() } {
            *out = answer;
        }
        result
    })
}

/// # Safety
/// As `crane_control_send`.
unsafe fn simple(
    control: *const CraneControl,
    kind: u32,
    timeout_ms: u32,
    response: *mut ControlResponse,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by the contract of the public callers.
        let control = unsafe { input(control, "the control client") }?;
        let mut answer = ControlResponse::default();
        let result = control.simple(kind, millis(timeout_ms), &mut answer);
        // SAFETY: by the contract of the public callers (NULL allowed).
        if let Some(out) = unsafe { response.as_mut() } {
            *out = answer;
        }
        result
    })
}

/// Pause the simulation (states keep coming, flagged `CRANE_PLANT_FLAGS_PAUSED`).
///
/// # Safety
/// `control` is a live client; `response` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn crane_control_pause(
    control: *const CraneControl,
    timeout_ms: u32,
    response: *mut ControlResponse,
) -> CraneStatus {
    // SAFETY: the same contract.
    unsafe { simple(control, handles::PAUSE, timeout_ms, response) }
}

/// Resume a paused simulation.
///
/// # Safety
/// `control` is a live client; `response` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn crane_control_resume(
    control: *const CraneControl,
    timeout_ms: u32,
    response: *mut ControlResponse,
) -> CraneStatus {
    // SAFETY: the same contract.
    unsafe { simple(control, handles::RESUME, timeout_ms, response) }
}

/// Reset the plant to its initial state at period 0 (inverters off, faults cleared).
///
/// # Safety
/// `control` is a live client; `response` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn crane_control_reset(
    control: *const CraneControl,
    timeout_ms: u32,
    response: *mut ControlResponse,
) -> CraneStatus {
    // SAFETY: the same contract.
    unsafe { simple(control, handles::RESET, timeout_ms, response) }
}

/// The default options of `crane_run` (see `crane_run_options` for each value).
#[no_mangle]
pub extern "C" fn crane_run_options_default() -> CraneRunOptions {
    CraneRunOptions::default()
}

/// The firmware-style runner: connect to `instance` as its controller and call `step` once per
/// control period until a limit of `options`, the plant's final state or Ctrl-C (with
/// `stop_on_ctrl_c`). The runner sets `answers_period`, stamps the send time, prints the timing
/// report (with `print_timing`) and answers the last state with both drives disabled. `options`
/// NULL means the defaults; `summary` may be NULL.
///
/// # Safety
/// `instance` is a NUL-terminated string; `options` is NULL or initialised (its `root_path`
/// NULL or a NUL-terminated string); `step` and `options->init` use their pointers only during
/// the call and do not unwind or `longjmp` out; `summary` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn crane_run(
    instance: *const c_char,
    options: *const CraneRunOptions,
    step: CraneControlStep,
    ctx: *mut c_void,
    summary: *mut CraneRunSummary,
) -> CraneStatus {
    guard(|| {
        // SAFETY: by this function's contract.
        let name = handles::instance_name(unsafe { opt_str(instance, "the instance name") }?)?;
        // SAFETY: by this function's contract (NULL allowed).
        let options = unsafe { options.as_ref() }.copied().unwrap_or_default();
        // SAFETY: by this function's contract.
        let root = unsafe { opt_str(options.root_path, "options->root_path") }?;
        let settings = runner::RunSettings {
            root: root.map(Into::into),
            options,
            step: step.ok_or_else(|| null("the control step"))?,
            ctx,
        };
        let result = runner::run_c(name, &settings)?;
        // SAFETY: by this function's contract (NULL allowed).
        if let Some(out) = unsafe { summary.as_mut() } {
            *out = result;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn last_message() -> String {
        // SAFETY: crane_last_error_message returns a NUL-terminated string that stays valid
        // until the next failing call on this thread.
        unsafe { CStr::from_ptr(crane_last_error_message()) }
            .to_string_lossy()
            .into_owned()
    }

    #[test]
    fn a_panic_becomes_a_status_and_a_message_not_an_unwind_into_c() {
        let st = guard(|| panic!("planted failure"));
        assert_eq!(st, CraneStatus::Panic);
        let msg = last_message();
        assert!(
            msg.contains("planted failure") && msg.contains("bug"),
            "{msg}"
        );
    }

    #[test]
    fn failures_keep_their_message_per_thread_and_successes_keep_the_last_one() {
        let st = guard(|| Err(Failure::new(CraneStatus::Timeout, "no state for 2s")));
        assert_eq!(st, CraneStatus::Timeout);
        assert_eq!(guard(|| Ok(())), CraneStatus::Ok);
        assert_eq!(last_message(), "no state for 2s");
        let other = std::thread::spawn(last_message).join().unwrap();
        assert_eq!(other, "", "another thread has its own (empty) message");
    }

    #[test]
    fn every_status_has_its_c_name_and_unknown_codes_are_named_so() {
        for s in CraneStatus::all() {
            // SAFETY: crane_status_name returns a static NUL-terminated string.
            let name = unsafe { CStr::from_ptr(crane_status_name(s as i32)) };
            assert_eq!(name, s.name());
            assert!(name.to_str().unwrap().starts_with("CRANE_STATUS_"));
        }
        // SAFETY: as above.
        let unknown = unsafe { CStr::from_ptr(crane_status_name(-1)) };
        assert_eq!(unknown.to_str().unwrap(), "unknown status");
    }

    #[test]
    fn null_arguments_are_invalid_not_crashes() {
        // SAFETY: NULL pointers are what is being tested; the functions check them.
        let st =
            unsafe { crane_connect(std::ptr::null(), std::ptr::null(), 0, std::ptr::null_mut()) };
        assert_eq!(st, CraneStatus::InvalidArgument);
        // SAFETY: as above.
        let st = unsafe { crane_receive(std::ptr::null(), 0, std::ptr::null_mut()) };
        assert_eq!(st, CraneStatus::InvalidArgument);
        assert!(last_message().contains("NULL"));
        // SAFETY: as above.
        let st = unsafe {
            crane_run(
                c"x".as_ptr(),
                std::ptr::null(),
                None,
                std::ptr::null_mut(),
                std::ptr::null_mut(),
            )
        };
        assert_eq!(st, CraneStatus::InvalidArgument);
        assert!(
            last_message().contains("control step"),
            "{}",
            last_message()
        );
    }
}
