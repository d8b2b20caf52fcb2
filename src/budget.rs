//! The memory and thread budget: the settings that multiply memory or threads
//! (`--texture-size`, `--jobs`) are checked against what the machine can hold before any
//! work, so a typo (`--jobs 100000`, `--texture-size 8192` on a small machine) is refused
//! with the figures instead of ending in the kernel's out-of-memory killer.
//!
//! A fit's peak memory is close to linear in the texture's texels: the texture stage holds,
//! per texel, two photo samples and a weight, a coverage mask, the side's colour-corrected
//! samples, the RGB atlas and its PNG (twice: in the OBJ bundle and inside the GLB). The
//! estimate is a fixed base (models, photos, mesh) plus [`BYTES_PER_TEXEL`] per texel, both
//! read off measured peak RSS (docs/results.md, "Limits"). The budget is half the machine's
//! physical memory, leaving the rest to the system and other programs.

use crate::error::{Error, Result};
use crate::io::human_bytes;

/// Peak bytes a fit holds per texture texel: the slope of peak RSS between texture sizes
/// 1024 and 2048 on the bundled sample is 141; rounded up for margin.
pub const BYTES_PER_TEXEL: u64 = 150;
/// Peak bytes of a fit apart from the texture (models, photos, mesh, exports): 32 MB
/// measured on the bundled sample's 800 x 1000 photos; doubled for larger photos.
pub const BASE_BYTES: u64 = 64 << 20;
/// Worker threads allowed per core without `--force-jobs`: two keep the cores busy while
/// a subject waits on the disk; more only multiply memory.
pub const JOBS_PER_CORE: usize = 2;
/// The budget when the machine's memory cannot be read (no `/proc/meminfo`).
pub const FALLBACK_BUDGET: u64 = 4 << 30;
/// The variable that sets the memory budget, in bytes.
pub const BUDGET_ENV: &str = "FACEFIT_MEMORY_BUDGET";

/// Whether `--jobs` may exceed [`max_jobs`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JobsLimit {
    /// At most the cores times [`JOBS_PER_CORE`].
    Cores,
    /// As many as asked (`--force-jobs`).
    Forced,
}

/// The cores this process may use.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, usize::from)
}

/// The most `--jobs` accepted without `--force-jobs`.
pub fn max_jobs() -> usize {
    cores() * JOBS_PER_CORE
}

/// Checks `--jobs`.
///
/// # Errors
/// [`Error::Setting`] for 0, or above [`max_jobs`] unless forced.
pub fn check_jobs(jobs: usize, limit: JobsLimit) -> Result<usize> {
    check_jobs_against(jobs, limit, cores())
}

fn check_jobs_against(jobs: usize, limit: JobsLimit, cores: usize) -> Result<usize> {
    if jobs == 0 {
        return Err(Error::Setting("--jobs 0: give at least 1".into()));
    }
    let max = cores * JOBS_PER_CORE;
    if jobs > max && limit == JobsLimit::Cores {
        return Err(Error::Setting(format!(
            "--jobs {jobs} is above {max} ({cores} cores x {JOBS_PER_CORE}); add --force-jobs to run that many anyway"
        )));
    }
    Ok(jobs)
}

/// The estimated peak memory of one fit with a `size` x `size` texture, bytes.
pub fn fit_bytes(texture_size: u32) -> u64 {
    let texels = u64::from(texture_size) * u64::from(texture_size);
    BASE_BYTES + BYTES_PER_TEXEL * texels
}

/// The memory budget, bytes: [`BUDGET_ENV`] when set, else half the physical memory.
///
/// # Errors
/// [`Error::Setting`] when the variable is set but not a positive whole number.
pub fn memory_budget() -> Result<u64> {
    if let Ok(v) = std::env::var(BUDGET_ENV) {
        return match v.trim().parse::<u64>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(Error::Setting(format!(
                "{BUDGET_ENV}={v:?}: give a number of bytes above 0"
            ))),
        };
    }
    Ok(physical_memory().map_or(FALLBACK_BUDGET, |m| m / 2))
}

/// `MemTotal` of `/proc/meminfo`, bytes.
fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Checks that `jobs` fits with a `texture_size` texture at once stay within the budget.
///
/// # Errors
/// [`Error::Setting`] with the estimate, the budget and what would fit.
pub fn check_memory(texture_size: u32, jobs: usize) -> Result<()> {
    check_memory_against(texture_size, jobs, memory_budget()?)
}

fn check_memory_against(texture_size: u32, jobs: usize, budget: u64) -> Result<()> {
    let one = fit_bytes(texture_size);
    let need = one.saturating_mul(jobs as u64);
    if need <= budget {
        return Ok(());
    }
    let what = if jobs == 1 {
        format!(
            "--texture-size {texture_size} needs about {}",
            human_bytes(one)
        )
    } else {
        format!(
            "--texture-size {texture_size} with --jobs {jobs} needs about {} ({} a fit)",
            human_bytes(need),
            human_bytes(one)
        )
    };
    let fits = budget / one;
    let advice = if jobs > 1 && fits >= 1 {
        format!("give --jobs {fits} or less, or a smaller texture")
    } else {
        "give a smaller texture".to_owned()
    };
    Err(Error::Setting(format!(
        "{what}, above the memory budget of {} (half the machine's memory; set {BUDGET_ENV} in bytes to change it): {advice}",
        human_bytes(budget)
    )))
}

/// The jobs a batch runs when `--jobs` is not given: one per core, fewer when the budget
/// holds fewer fits at `texture_size`, and at least one.
pub fn default_jobs(texture_size: u32) -> Result<usize> {
    let fits = memory_budget()? / fit_bytes(texture_size);
    Ok(cores()
        .min(usize::try_from(fits).unwrap_or(usize::MAX))
        .max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_above_twice_the_cores_are_refused_unless_forced() {
        assert_eq!(check_jobs_against(8, JobsLimit::Cores, 4).unwrap(), 8);
        let err = check_jobs_against(100_000, JobsLimit::Cores, 4)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--jobs 100000 is above 8 (4 cores x 2)") && err.contains("--force-jobs"),
            "{err}"
        );
        assert_eq!(check_jobs_against(9, JobsLimit::Forced, 4).unwrap(), 9);
        assert!(check_jobs_against(0, JobsLimit::Forced, 4).is_err());
    }

    #[test]
    fn a_texture_beyond_the_budget_is_refused_with_the_figures() {
        let budget = 6u64 << 30;
        assert!(check_memory_against(1024, 1, budget).is_ok());
        let err = check_memory_against(8192, 1, budget)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("--texture-size 8192 needs about 9.")
                && err.contains("memory budget of 6 GiB")
                && err.contains(BUDGET_ENV),
            "{err}"
        );
    }

    #[test]
    fn jobs_times_texture_memory_is_what_the_budget_bounds() {
        let budget = 6u64 << 30;
        assert!(check_memory_against(2048, 4, budget).is_ok());
        let err = check_memory_against(4096, 8, budget)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("with --jobs 8") && err.contains("give --jobs 2 or less"),
            "{err}"
        );
    }
}
