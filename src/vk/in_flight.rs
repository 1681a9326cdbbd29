//! What ties host access to GPU use: every submission of a [`Commands`](super::Commands) has a
//! number, and every buffer or image a recording uses is stamped with the number of the
//! submission that will use it. Mapping it for the host (`Buffer::write`, `Buffer::bytes`,
//! `Image::read_pixels`) or destroying it first waits for that submission, so no caller's
//! discipline is needed for soundness: the types enforce it.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use super::handles::Fence;
use crate::{Error, Result};

/// A fence and the numbers of the submissions made and finished on it.
pub(crate) struct Submissions {
    fence: Fence,
    /// Submissions made (the last one's number).
    submitted: AtomicU64,
    /// Submissions known finished; waiting is serialised by this lock.
    completed: Mutex<u64>,
}

impl Submissions {
    pub(crate) fn new(fence: Fence) -> Submissions {
        Submissions {
            fence,
            submitted: AtomicU64::new(0),
            completed: Mutex::new(0),
        }
    }

    /// The fence to signal with the next submission.
    pub(crate) fn fence(&self) -> &Fence {
        &self.fence
    }

    /// The number the next submission will have.
    pub(crate) fn next(&self) -> u64 {
        self.submitted.load(Ordering::SeqCst) + 1
    }

    /// Records that a submission was made on the fence.
    pub(crate) fn submitted(&self) {
        self.submitted.fetch_add(1, Ordering::SeqCst);
    }

    /// Waits until submission `n` has finished. Returns at once when it has, or when it was
    /// never made (a recording that was not submitted used nothing). Each submission's fence
    /// is waited and reset once, whoever waits first.
    pub(crate) fn wait_for(&self, n: u64) -> Result<()> {
        let mut completed = self
            .completed
            .lock()
            .map_err(|_| Error::Internal("a fence's lock is poisoned".into()))?;
        let submitted = self.submitted.load(Ordering::SeqCst);
        if n <= *completed || n > submitted {
            return Ok(());
        }
        let waited = self.fence.wait_and_reset();
        // On an error the fence was reset after the device went idle: nothing is pending.
        *completed = submitted;
        waited
    }

    /// Waits for every submission made.
    pub(crate) fn wait_all(&self) -> Result<()> {
        self.wait_for(self.submitted.load(Ordering::SeqCst))
    }
}

/// The last submission that uses a resource, if any.
#[derive(Default)]
pub(crate) struct LastUse(Mutex<Option<(Arc<Submissions>, u64)>>);

impl LastUse {
    /// Stamps the resource as used by submission `n` of `by`.
    pub(crate) fn stamp(&self, by: &Arc<Submissions>, n: u64) {
        if let Ok(mut last) = self.0.lock() {
            *last = Some((by.clone(), n));
        }
    }

    /// Waits until the GPU no longer uses the resource.
    pub(crate) fn wait(&self) -> Result<()> {
        let last = self
            .0
            .lock()
            .map_err(|_| Error::Internal("a resource's lock is poisoned".into()))?
            .clone();
        match last {
            Some((by, n)) => by.wait_for(n),
            None => Ok(()),
        }
    }
}
