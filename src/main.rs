//! The `facefit` binary: all logic lives in the library's [`facefit::cli`].

fn main() {
    std::process::exit(facefit::cli::main());
}
