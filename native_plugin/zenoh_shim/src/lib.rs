//! vrprop_zenoh_shim: our own small C ABI over the `zenoh` crate.
//!
//! Internal to the native plugin: the public API is `vrprop.h`, and `src/transport/zenoh_shim.h`
//! declares these functions for the C++ side. Every entry point returns an `i32` status (0 = ok,
//! the same negative values as `vrp_status`), records a message for `vrpz_last_error`, and never
//! unwinds across the boundary.

use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::{Config, Session, Wait};

/// Version of this shim's C ABI; the plugin checks it at start-up.
pub const VRPZ_ABI_VERSION: u32 = 2;

const OK: i32 = 0;
const INVALID_ARGUMENT: i32 = -1;
const TRANSPORT: i32 = -6;
const INTERNAL: i32 = -100;

type Failure = (i32, String);

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: String) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Runs an entry point's body: maps its error and any panic to a status and a message.
fn guard<F: FnOnce() -> Result<(), Failure>>(function: &str, body: F) -> i32 {
    match catch_unwind(AssertUnwindSafe(body)) {
        Ok(Ok(())) => OK,
        Ok(Err((status, message))) => {
            set_last_error(format!("{function}: {message}"));
            status
        }
        Err(_) => {
            set_last_error(format!("{function}: internal error (panic in the zenoh shim)"));
            INTERNAL
        }
    }
}

fn transport<E: std::fmt::Display>(what: &'static str) -> impl Fn(E) -> Failure {
    move |e| (TRANSPORT, format!("{what}: {e}"))
}

unsafe fn text<'a>(p: *const c_char, what: &str) -> Result<&'a str, Failure> {
    if p.is_null() {
        return Err((INVALID_ARGUMENT, format!("{what} is NULL")));
    }
    CStr::from_ptr(p).to_str().map_err(|_| (INVALID_ARGUMENT, format!("{what} is not UTF-8")))
}

unsafe fn handle<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, Failure> {
    p.as_mut().ok_or_else(|| (INVALID_ARGUMENT, format!("{what} is NULL")))
}

fn out_ptr<T>(out: *mut *mut T) -> Result<(), Failure> {
    if out.is_null() {
        Err((INVALID_ARGUMENT, "output pointer is NULL".into()))
    } else {
        Ok(())
    }
}

#[no_mangle]
pub extern "C" fn vrpz_abi_version() -> u32 {
    VRPZ_ABI_VERSION
}

/// NUL-terminated zenoh crate version this shim was built against (static storage).
#[no_mangle]
pub extern "C" fn vrpz_zenoh_version() -> *const c_char {
    concat!("1.10.2", "\0").as_ptr() as *const c_char
}

/// The message of the last failing call on this thread ("" if none). Valid until the next call.
#[no_mangle]
pub extern "C" fn vrpz_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

// ---- session ---------------------------------------------------------------------------------

pub struct VrpzSession(Session);

/// Opens a zenoh session from a JSON5 config (the text, not a path).
#[no_mangle]
pub unsafe extern "C" fn vrpz_session_open(config_json5: *const c_char, out: *mut *mut VrpzSession) -> i32 {
    guard("vrpz_session_open", || {
        out_ptr(out)?;
        let text = text(config_json5, "config")?;
        let config = Config::from_json5(text).map_err(|e| (INVALID_ARGUMENT, format!("invalid zenoh config: {e}")))?;
        let session = zenoh::open(config).wait().map_err(transport("cannot open zenoh session"))?;
        *out = Box::into_raw(Box::new(VrpzSession(session)));
        Ok(())
    })
}

/// Closes and frees a session (NULL is a no-op). Publishers and subscribers must be gone first.
#[no_mangle]
pub unsafe extern "C" fn vrpz_session_close(session: *mut VrpzSession) -> i32 {
    guard("vrpz_session_close", || {
        if session.is_null() {
            return Ok(());
        }
        let s = Box::from_raw(session);
        s.0.close().wait().map_err(transport("closing the zenoh session"))
    })
}

// ---- publisher -------------------------------------------------------------------------------

pub struct VrpzPublisher(Publisher<'static>);

/// Declares an express (unbatched) publisher that drops rather than blocks under congestion:
/// a late pose is worth less than the next one.
#[no_mangle]
pub unsafe extern "C" fn vrpz_publisher_declare(
    session: *mut VrpzSession,
    key_expr: *const c_char,
    out: *mut *mut VrpzPublisher,
) -> i32 {
    guard("vrpz_publisher_declare", || {
        out_ptr(out)?;
        let s = handle(session, "session")?;
        let key = text(key_expr, "key expression")?.to_owned();
        let publisher = s
            .0
            .declare_publisher(key)
            .express(true)
            .congestion_control(CongestionControl::Drop)
            .wait()
            .map_err(transport("cannot declare publisher"))?;
        *out = Box::into_raw(Box::new(VrpzPublisher(publisher)));
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn vrpz_publisher_put(publisher: *mut VrpzPublisher, data: *const u8, len: usize) -> i32 {
    guard("vrpz_publisher_put", || {
        let p = handle(publisher, "publisher")?;
        if data.is_null() && len != 0 {
            return Err((INVALID_ARGUMENT, "data is NULL".into()));
        }
        let bytes = if len == 0 { Vec::new() } else { std::slice::from_raw_parts(data, len).to_vec() };
        p.0.put(bytes).wait().map_err(transport("put failed"))
    })
}

/// Sets *matching to 1 when at least one subscriber matches the publisher's key, else 0.
#[no_mangle]
pub unsafe extern "C" fn vrpz_publisher_matching(publisher: *mut VrpzPublisher, matching: *mut i32) -> i32 {
    guard("vrpz_publisher_matching", || {
        let p = handle(publisher, "publisher")?;
        let m = handle(matching, "matching")?;
        let status = p.0.matching_status().wait().map_err(transport("matching status"))?;
        *m = status.matching() as i32;
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn vrpz_publisher_undeclare(publisher: *mut VrpzPublisher) -> i32 {
    guard("vrpz_publisher_undeclare", || {
        if publisher.is_null() {
            return Ok(());
        }
        Box::from_raw(publisher).0.undeclare().wait().map_err(transport("undeclaring publisher"))
    })
}

// ---- subscriber ------------------------------------------------------------------------------

/// Called on a zenoh thread for every sample: key (not NUL-terminated) and payload, both valid
/// only during the call.
pub type VrpzSampleFn = extern "C" fn(ctx: *mut c_void, key: *const c_char, key_len: usize, data: *const u8, len: usize);
/// Called exactly once, after the last call of the sample callback (as zenoh-c closures' drop).
pub type VrpzDropFn = Option<extern "C" fn(ctx: *mut c_void)>;

struct Closure {
    call: VrpzSampleFn,
    drop: VrpzDropFn,
    ctx: *mut c_void,
}

// The context belongs to the caller, who promised (in vrprop.h) that it may be used from any thread.
unsafe impl Send for Closure {}
unsafe impl Sync for Closure {}

impl Drop for Closure {
    fn drop(&mut self) {
        if let Some(d) = self.drop {
            d(self.ctx);
        }
    }
}

pub struct VrpzSubscriber(Subscriber<()>);

/// Declares a subscriber. `drop(ctx)` runs exactly once: after the last callback once the
/// subscriber is undeclared, or before this function returns if declaration fails.
#[no_mangle]
pub unsafe extern "C" fn vrpz_subscriber_declare(
    session: *mut VrpzSession,
    key_expr: *const c_char,
    call: Option<VrpzSampleFn>,
    drop: VrpzDropFn,
    ctx: *mut c_void,
    out: *mut *mut VrpzSubscriber,
) -> i32 {
    // Owning the closure first means every early return below still runs `drop`.
    let call = match call {
        Some(c) => c,
        None => {
            if let Some(d) = drop {
                d(ctx);
            }
            set_last_error("vrpz_subscriber_declare: callback is NULL".into());
            return INVALID_ARGUMENT;
        }
    };
    let closure = Closure { call, drop, ctx };
    guard("vrpz_subscriber_declare", move || {
        out_ptr(out)?;
        let s = handle(session, "session")?;
        let key = text(key_expr, "key expression")?.to_owned();
        let subscriber = s
            .0
            .declare_subscriber(key)
            .callback(move |sample| {
                let closure = &closure;
                let _ = catch_unwind(AssertUnwindSafe(|| {
                    let key = sample.key_expr().as_str();
                    let payload = sample.payload().to_bytes();
                    (closure.call)(closure.ctx, key.as_ptr() as *const c_char, key.len(), payload.as_ptr(), payload.len());
                }));
            })
            .wait()
            .map_err(transport("cannot declare subscriber"))?;
        *out = Box::into_raw(Box::new(VrpzSubscriber(subscriber)));
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn vrpz_subscriber_undeclare(subscriber: *mut VrpzSubscriber) -> i32 {
    guard("vrpz_subscriber_undeclare", || {
        if subscriber.is_null() {
            return Ok(());
        }
        Box::from_raw(subscriber).0.undeclare().wait().map_err(transport("undeclaring subscriber"))
    })
}

// ---- liveliness ------------------------------------------------------------------------------

pub struct VrpzToken(LivelinessToken);

/// Declares a liveliness token: subscribers see it appear now and vanish when it is undeclared
/// or this process dies.
#[no_mangle]
pub unsafe extern "C" fn vrpz_token_declare(session: *mut VrpzSession, key_expr: *const c_char, out: *mut *mut VrpzToken) -> i32 {
    guard("vrpz_token_declare", || {
        out_ptr(out)?;
        let s = handle(session, "session")?;
        let key = text(key_expr, "key expression")?.to_owned();
        let token = s.0.liveliness().declare_token(key).wait().map_err(transport("cannot declare liveliness token"))?;
        *out = Box::into_raw(Box::new(VrpzToken(token)));
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn vrpz_token_undeclare(token: *mut VrpzToken) -> i32 {
    guard("vrpz_token_undeclare", || {
        if token.is_null() {
            return Ok(());
        }
        Box::from_raw(token).0.undeclare().wait().map_err(transport("undeclaring liveliness token"))
    })
}

#[cfg(test)]
mod tests;
