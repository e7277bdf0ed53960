//! MuJoCo's messages for a host that must outlive them (the Python binding). By default a MuJoCo
//! error ends the process and a warning is printed and appended to MUJOCO_LOG.TXT. After
//! [`install`], an error unwinds out of the MuJoCo call as a [`MujocoError`] panic that
//! [`catch`] turns into a value (MuJoCo's own Python bindings throw a C++ exception from the same
//! handler: MuJoCo's C code is unwound through, never resumed), and warnings are queued for
//! [`take_warnings`]. A throw still sees its warnings through the data's counters, so its
//! verdict (`valid`) does not depend on this.
use mujoco_rs::mujoco_c::{mjLogMessage, mju_setLogHandler};
use mujoco_rs::wrappers::mj_logging::MjtLogLevel;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::{Mutex, Once};

/// A MuJoCo error (mju_error): the call that raised it did not finish.
#[derive(Debug, Clone, PartialEq)]
pub struct MujocoError(pub String);

impl std::fmt::Display for MujocoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "MuJoCo error: {}", self.0)
    }
}

impl std::error::Error for MujocoError {}

/// Warnings kept until someone takes them; beyond this only the count grows.
const MAX_QUEUED: usize = 64;

struct Queue {
    messages: Vec<String>,
    dropped: usize,
}

static WARNINGS: Mutex<Queue> = Mutex::new(Queue { messages: Vec::new(), dropped: 0 });
static INSTALL: Once = Once::new();

/// The message on one line: MuJoCo's subject, then its body's lines joined by "; ".
fn message_text(msg: &mjLogMessage) -> String {
    let parts = msg.subject().lines().chain(msg.body().into_iter().flat_map(str::lines));
    parts.map(str::trim).filter(|p| !p.is_empty()).collect::<Vec<_>>().join("; ")
}

/// "C-unwind": an error leaves through MuJoCo's frames as a panic, as the handler must not return.
unsafe extern "C-unwind" fn handler(raw: *const mjLogMessage) {
    // SAFETY: MuJoCo passes a valid message that lives for the call.
    let msg = unsafe { &*raw };
    match msg.level() {
        MjtLogLevel::mjLOG_ERROR => std::panic::panic_any(MujocoError(message_text(msg))),
        MjtLogLevel::mjLOG_WARNING => {
            let mut q = WARNINGS.lock().unwrap_or_else(|e| e.into_inner());
            if q.messages.len() < MAX_QUEUED {
                q.messages.push(message_text(msg));
            } else {
                q.dropped += 1;
            }
        }
        _ => {}
    }
}

/// Installs the handler (once per process) and keeps the panic hook quiet about MuJoCo errors,
/// which [`catch`] reports. Call it before any thread uses MuJoCo.
pub fn install() {
    INSTALL.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if info.payload().downcast_ref::<MujocoError>().is_none() {
                previous(info);
            }
        }));
        // SAFETY: the handler has the C ABI MuJoCo calls with (C-unwind only adds unwinding), and
        // this runs before any other thread of the host uses MuJoCo.
        unsafe {
            let f: unsafe extern "C-unwind" fn(*const mjLogMessage) = handler;
            mju_setLogHandler(Some(std::mem::transmute::<unsafe extern "C-unwind" fn(*const mjLogMessage), unsafe extern "C" fn(*const mjLogMessage)>(f)));
        }
    });
}

/// Runs `f`; a MuJoCo error raised inside it comes back as `Err`. Other panics go on unwinding.
pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, MujocoError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(v) => Ok(v),
        Err(payload) => match payload.downcast::<MujocoError>() {
            Ok(e) => Err(*e),
            Err(other) => resume_unwind(other),
        },
    }
}

/// The queued warnings, oldest first, and how many did not fit in the queue.
pub fn take_warnings() -> (Vec<String>, usize) {
    let mut q = WARNINGS.lock().unwrap_or_else(|e| e.into_inner());
    let dropped = std::mem::take(&mut q.dropped);
    (std::mem::take(&mut q.messages), dropped)
}

/// Raises a MuJoCo error through MuJoCo itself (mju_error), for tests of the handler.
pub fn raise_for_test(text: &str) {
    mujoco_rs::wrappers::mj_logging::log_error(text);
}

/// Issues a MuJoCo warning through MuJoCo itself (mju_warning), for tests of the handler.
pub fn warn_for_test(text: &str) {
    mujoco_rs::wrappers::mj_logging::log_warning(text);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mujoco_error_comes_back_as_a_value_and_the_process_goes_on() {
        install();
        assert_eq!(catch(|| raise_for_test("deliberate")), Err(MujocoError("deliberate".into())));
        assert_eq!(catch(|| 7), Ok(7));
    }

    #[test]
    fn warnings_are_queued_not_printed() {
        install();
        let _ = take_warnings();
        warn_for_test("first");
        warn_for_test("second");
        let (messages, dropped) = take_warnings();
        assert_eq!(dropped, 0);
        // Tests run in parallel and other tests' throws may warn too: ours are there, in order.
        let ours: Vec<_> = messages.iter().filter(|m| *m == "first" || *m == "second").collect();
        assert_eq!(ours, ["first", "second"]);
    }

    #[test]
    fn other_panics_are_not_swallowed() {
        install();
        let r = std::panic::catch_unwind(|| catch(|| panic!("not MuJoCo")));
        assert!(r.is_err());
    }
}
