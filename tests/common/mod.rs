//! What every command-line test needs: the real `facefit` binary run in a folder, and its
//! stderr as text. Each test crate uses some of it, hence the dead-code allowance.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Runs the built `facefit` binary with `args` in `cwd` and waits for it.
pub fn facefit(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_facefit"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the facefit binary runs")
}

/// The process's stderr, lossily decoded.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
