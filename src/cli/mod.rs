//! Command-line interface (placeholder).

/// Runs the command line and returns the process exit code.
pub fn main() -> i32 {
    0
}
