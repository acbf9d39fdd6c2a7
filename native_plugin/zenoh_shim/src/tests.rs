//! The shim through its own C ABI: what the C++ plugin relies on.
use super::*;
use std::ffi::CString;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// The plugin's default loopback config: a deeper tx queue than zenoh's 2 batches, so a burst of
/// express puts on a busy machine is not dropped.
fn config(role: &str, port: u16) -> CString {
    CString::new(format!(
        r#"{{"mode":"peer","{role}":{{"endpoints":["tcp/127.0.0.1:{port}"]}},"scouting":{{"multicast":{{"enabled":false}}}},"transport":{{"link":{{"tx":{{"queue":{{"size":{{"data":16}}}}}}}}}}}}"#
    ))
    .unwrap()
}

fn open(cfg: &CString) -> *mut VrpzSession {
    let mut s = std::ptr::null_mut();
    let rc = unsafe { vrpz_session_open(cfg.as_ptr(), &mut s) };
    assert_eq!(rc, OK, "{}", last_error());
    s
}

fn last_error() -> String {
    unsafe { CStr::from_ptr(vrpz_last_error()) }.to_string_lossy().into_owned()
}

#[derive(Default)]
struct Received {
    samples: Mutex<Vec<(String, Vec<u8>)>>,
    drops: AtomicUsize,
}

extern "C" fn on_sample(ctx: *mut c_void, key: *const c_char, key_len: usize, data: *const u8, len: usize) {
    let r = unsafe { &*(ctx as *const Received) };
    let key = unsafe { std::str::from_utf8(std::slice::from_raw_parts(key as *const u8, key_len)) }.unwrap().to_owned();
    let data = unsafe { std::slice::from_raw_parts(data, len) }.to_vec();
    r.samples.lock().unwrap().push((key, data));
}

extern "C" fn on_drop(ctx: *mut c_void) {
    unsafe { &*(ctx as *const Received) }.drops.fetch_add(1, Ordering::SeqCst);
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !done() {
        assert!(t0.elapsed() < Duration::from_secs(10), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn reports_abi_and_zenoh_versions() {
    assert_eq!(vrpz_abi_version(), VRPZ_ABI_VERSION);
    assert_eq!(unsafe { CStr::from_ptr(vrpz_zenoh_version()) }.to_str().unwrap(), "1.10.2");
}

#[test]
fn publishes_to_a_subscriber_in_another_session_and_drops_once() {
    let port = free_port();
    let listener = open(&config("listen", port));
    let connector = open(&config("connect", port));
    let received = Box::new(Received::default());
    let ctx = &*received as *const Received as *mut c_void;
    let key = CString::new("vrprop/test/prop/cup/state").unwrap();
    let wildcard = CString::new("vrprop/**").unwrap();
    let mut sub = std::ptr::null_mut();
    assert_eq!(unsafe { vrpz_subscriber_declare(listener, wildcard.as_ptr(), Some(on_sample), Some(on_drop), ctx, &mut sub) }, OK);
    let mut publisher = std::ptr::null_mut();
    assert_eq!(unsafe { vrpz_publisher_declare(connector, key.as_ptr(), &mut publisher) }, OK);
    wait_until("a matching subscriber", || {
        let mut m = 0;
        unsafe { vrpz_publisher_matching(publisher, &mut m) };
        m == 1
    });
    for i in 0..20u8 {
        assert_eq!(unsafe { vrpz_publisher_put(publisher, [i, 1, 2].as_ptr(), 3) }, OK);
    }
    wait_until("20 samples", || received.samples.lock().unwrap().len() == 20);
    let samples = received.samples.lock().unwrap().clone();
    assert!(samples.iter().all(|(k, _)| k == "vrprop/test/prop/cup/state"));
    assert_eq!(samples.iter().map(|(_, d)| d[0]).collect::<Vec<_>>(), (0..20).collect::<Vec<u8>>());
    assert_eq!(received.drops.load(Ordering::SeqCst), 0);
    unsafe {
        assert_eq!(vrpz_subscriber_undeclare(sub), OK);
        assert_eq!(received.drops.load(Ordering::SeqCst), 1, "drop runs once, when the subscriber goes");
        assert_eq!(vrpz_publisher_undeclare(publisher), OK);
        assert_eq!(vrpz_session_close(connector), OK);
        assert_eq!(vrpz_session_close(listener), OK);
    }
}

#[test]
fn bad_config_is_an_invalid_argument_with_a_message() {
    let cfg = CString::new("{ mode: 'peer', this is not json5").unwrap();
    let mut s = std::ptr::null_mut();
    assert_eq!(unsafe { vrpz_session_open(cfg.as_ptr(), &mut s) }, INVALID_ARGUMENT);
    assert!(s.is_null());
    assert!(last_error().contains("invalid zenoh config"), "{}", last_error());
}

#[test]
fn failed_subscriber_declaration_still_drops_the_context() {
    let received = Received::default();
    let ctx = &received as *const Received as *mut c_void;
    let mut sub = std::ptr::null_mut();
    let key = CString::new("vrprop/**").unwrap();
    let rc = unsafe { vrpz_subscriber_declare(std::ptr::null_mut(), key.as_ptr(), Some(on_sample), Some(on_drop), ctx, &mut sub) };
    assert_eq!(rc, INVALID_ARGUMENT);
    assert_eq!(received.drops.load(Ordering::SeqCst), 1);
    let rc = unsafe { vrpz_subscriber_declare(std::ptr::null_mut(), key.as_ptr(), None, Some(on_drop), ctx, &mut sub) };
    assert_eq!(rc, INVALID_ARGUMENT);
    assert_eq!(received.drops.load(Ordering::SeqCst), 2);
}

#[test]
fn null_handles_are_errors_not_crashes() {
    let mut m = 0;
    unsafe {
        assert_eq!(vrpz_publisher_put(std::ptr::null_mut(), std::ptr::null(), 0), INVALID_ARGUMENT);
        assert_eq!(vrpz_publisher_matching(std::ptr::null_mut(), &mut m), INVALID_ARGUMENT);
        assert_eq!(vrpz_session_close(std::ptr::null_mut()), OK);
    }
}
