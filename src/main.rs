//! The plumb command line: parses arguments, drives progress bars, maps errors to exit codes.

fn main() {
    std::process::exit(0);
}
