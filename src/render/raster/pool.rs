//! Set-up buffers a render on this thread held, kept for the next render's meshes.
//!
//! Why: a set-up is about 300 bytes, so a mesh's set-ups run to megabytes; a fresh buffer
//! per mesh and render is fresh memory from the system each time (malloc maps buffers
//! this large), and its page faults were three quarters of a synthetic photo pair's (about
//! 1 500 faults a pair, some 5% of its time). Per thread, so no locking; at most
//! [`KEPT_SETUP_BUFFERS`] are kept, so the memory held is a render's worth.

use super::setup::Setup;
use std::cell::RefCell;

/// Buffers kept per thread: a render's meshes (the synthetic head has nine).
pub(super) const KEPT_SETUP_BUFFERS: usize = 16;

thread_local! {
    static KEPT: RefCell<Vec<Vec<Option<Setup>>>> = const { RefCell::new(Vec::new()) };
}

/// An empty buffer, with the capacity of one an earlier render on this thread used.
pub(super) fn take() -> Vec<Option<Setup>> {
    KEPT.with(|k| k.borrow_mut().pop()).unwrap_or_default()
}

/// Keeps `buffer` (emptied) for a later [`take`].
pub(super) fn keep(mut buffer: Vec<Option<Setup>>) {
    buffer.clear();
    KEPT.with(|k| {
        let mut kept = k.borrow_mut();
        if kept.len() < KEPT_SETUP_BUFFERS {
            kept.push(buffer);
        }
    });
}
