//! The command line: flags are parsed by clap and turned into validated settings before any
//! work starts, so a bad flag costs nothing; every failure is one line on stderr naming the
//! file and the problem. Exit codes: 0 ok, 1 failed, 2 bad usage, 3 a batch finished with
//! some subjects failed.

pub mod animate;
mod batch;
mod demo;
mod detect;
mod eval;
mod eval_reference;
mod fit;
mod review;
mod soundtrack;
mod synth;

use clap::{Parser, Subcommand};

/// Exit code: success.
pub const EXIT_OK: i32 = 0;
/// Exit code: the command failed.
pub const EXIT_FAILED: i32 = 1;
/// Exit code: the command line was wrong.
pub const EXIT_USAGE: i32 = 2;
/// Exit code: a batch finished but some subjects failed (see its summary).
pub const EXIT_BATCH_PARTIAL: i32 = 3;

/// facefit: two photos of a face, front and side, to an animation-ready 3D face with
/// Waters' muscles, and its animation.
#[derive(Debug, Parser)]
#[command(name = "facefit", version, propagate_version = true)]
#[command(
    after_help = "Examples:\n  facefit demo -o out/demo\n  facefit detect --front front.jpg --side side.jpg -o subject/landmarks.json\n  facefit fit subject/landmarks.json -o out/subject\n  facefit animate out/subject/model.json --expression happiness -o out/happy\n  facefit review subject/landmarks.json\n\nLimits, raised by environment variables (bytes): photo files FACEFIT_MAX_PHOTO_BYTES (256 MiB),\nJSON files FACEFIT_MAX_JSON_BYTES (64 MiB), sequence and speech track files FACEFIT_MAX_SEQUENCE_BYTES (4 MiB),\naudio files FACEFIT_MAX_AUDIO_BYTES (512 MiB);\nmemory budget of --texture-size x --jobs FACEFIT_MEMORY_BUDGET (half the machine's memory)."
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole pipeline on the bundled sample subject: fit, texture, export, animate.
    Demo(demo::DemoArgs),
    /// Proposes the landmarks on a front and/or side photo (keeps an operator's points).
    Detect(detect::DetectArgs),
    /// The customized, animation-ready model from a landmark file.
    Fit(fit::FitArgs),
    /// Renders an expression or a sequence on a fitted model as PNG frames and a GIF.
    Animate(animate::AnimateArgs),
    /// The operator's review page in a browser, served on 127.0.0.1 only.
    Review(review::ReviewArgs),
    /// Synthetic photo pairs of many people with exact ground truth.
    Synth(synth::SynthArgs),
    /// Detection and fit accuracy on a set whose subjects carry truth files, or detection
    /// accuracy on real photos with reference points (--reference).
    Eval(eval::EvalArgs),
    /// A whole photo set, in parallel, resumable, one failure never stopping the rest.
    Batch(batch::BatchArgs),
}

/// Runs the command line and returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are "errors" to clap but succeed.
            let code = if e.use_stderr() { EXIT_USAGE } else { EXIT_OK };
            let _ = e.print();
            return code;
        }
    };
    let result = match cli.command {
        Command::Demo(a) => a.settings().and_then(|s| demo::run(&s)),
        Command::Detect(a) => a.settings().and_then(|s| detect::run(&s)),
        Command::Fit(a) => a.settings().and_then(|s| fit::run(&s)),
        Command::Animate(a) => a.settings().and_then(|s| animate::run(&s)),
        Command::Review(a) => a.settings().and_then(review::run),
        Command::Synth(a) => a.settings().and_then(|s| synth::run(&s)),
        Command::Eval(a) => a.settings().and_then(|s| eval::run(&s)),
        Command::Batch(a) => match a.settings().and_then(|s| batch::run(&s)) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
    };
    match result {
        Ok(()) => EXIT_OK,
        Err(crate::Error::Setting(m)) => {
            eprintln!("facefit: {m}");
            EXIT_USAGE
        }
        Err(e) => {
            eprintln!("facefit: {e}");
            EXIT_FAILED
        }
    }
}
