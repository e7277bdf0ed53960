fn main() {
    if let Err(err) = safethrow::cli::run() {
        // A reader that closed the pipe (`safethrow … | head`) is not a failure worth a message.
        let broken_pipe = err
            .chain()
            .any(|e| e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe));
        if broken_pipe {
            std::process::exit(0);
        }
        // One line that names the problem (with its context chain), never a backtrace.
        eprintln!("error: {err:#}");
        std::process::exit(1);
    }
}
