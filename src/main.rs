fn main() {
    if let Err(err) = safethrow::cli::run() {
        // One line that names the problem (with its context chain), never a backtrace.
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}
