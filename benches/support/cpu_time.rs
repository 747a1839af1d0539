//! Thread CPU time for the benches' interleaved timings (shared by several bench targets).

/// This thread's CPU time in seconds (Linux `CLOCK_THREAD_CPUTIME_ID`, through the C library
/// std already links): on the shared machine a pass is often descheduled for half its wall
/// time, which CPU time does not count. Elsewhere: wall time.
pub fn thread_cpu_s() -> f64 {
    #[cfg(target_os = "linux")]
    {
        #[repr(C)]
        struct Timespec {
            s: i64,
            ns: i64,
        }
        extern "C" {
            fn clock_gettime(clock: i32, t: *mut Timespec) -> i32;
        }
        let mut t = Timespec { s: 0, ns: 0 };
        // SAFETY: clock_gettime writes one timespec to a valid pointer; 3 = THREAD_CPUTIME_ID
        if unsafe { clock_gettime(3, &mut t) } == 0 {
            return t.s as f64 + t.ns as f64 * 1e-9;
        }
    }
    use std::sync::OnceLock;
    static T0: OnceLock<std::time::Instant> = OnceLock::new();
    T0.get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}
