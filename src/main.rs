// glibc's malloc tuning knobs (malloc.h).
unsafe extern "C" {
    fn mallopt(param: i32, value: i32) -> i32;
}
const M_TRIM_THRESHOLD: i32 = -1;
const M_TOP_PAD: i32 = -2;
const M_MMAP_THRESHOLD: i32 = -3;

/// The learner allocates and frees the same tensor sizes every update. With glibc's defaults the
/// larger ones are mmap'ed and unmapped each time, so every update pays fresh page faults; keep
/// them on the heap and the heap untrimmed instead.
fn tune_malloc() {
    // SAFETY: mallopt only sets allocator parameters; called before any other thread exists.
    unsafe {
        mallopt(M_MMAP_THRESHOLD, 32 << 20);
        mallopt(M_TRIM_THRESHOLD, 1 << 30);
        mallopt(M_TOP_PAD, 64 << 20);
    }
}

fn main() {
    tune_malloc();
    if let Err(err) = safethrow::cli::run() {
        // A reader that closed the pipe (`safethrow … | head`) is not a failure worth a message.
        let broken_pipe = err
            .chain()
            .any(|e| e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe));
        if broken_pipe {
            std::process::exit(0);
        }
        // One line that names the problem (with its context chain), never a backtrace.
        eprintln!("error: {}", safethrow::cli::error_line(&err));
        std::process::exit(1);
    }
}
