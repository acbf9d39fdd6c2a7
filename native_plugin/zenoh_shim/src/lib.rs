//! vrprop_zenoh_shim: our own small C ABI over the `zenoh` crate.
//!
//! Internal to the native plugin: the public API is `vrprop.h`. Every entry point returns an
//! `i32` status (0 = ok) and never unwinds across the boundary.

use std::ffi::c_char;
use std::panic::catch_unwind;

/// Version of this shim's C ABI; the plugin checks it at start-up.
pub const VRPZ_ABI_VERSION: u32 = 1;

#[no_mangle]
pub extern "C" fn vrpz_abi_version() -> u32 {
    VRPZ_ABI_VERSION
}

/// NUL-terminated zenoh crate version this shim was built against (static storage).
#[no_mangle]
pub extern "C" fn vrpz_zenoh_version() -> *const c_char {
    catch_unwind(|| concat!("1.10.2", "\0").as_ptr() as *const c_char).unwrap_or(std::ptr::null())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CStr;

    #[test]
    fn reports_abi_and_zenoh_versions() {
        assert_eq!(vrpz_abi_version(), 1);
        let v = unsafe { CStr::from_ptr(vrpz_zenoh_version()) }.to_str().unwrap();
        assert_eq!(v, "1.10.2");
    }
}
