//! One study after another on the same instances: what a sweep's worker runs its variants on.

use crate::error::Error;
use crate::image::Image;
use crate::study::{run_loaded, validate, RunOptions, Summary};
use crate::system::System;
use std::sync::Arc;
use std::time::Instant;

/// Runs one study after another on one set of instances, as a sweep's worker does: the
/// first run instantiates the system from the image, each later one resets it
/// ([`System::restart`]: fmi2Reset, then the parameter set and the run's values again), so
/// that a run costs its simulation and not a load. Each run gives what [`crate::study::run`] would give
/// for the same options (tests/study/sweep_reuse.rs compares them bit for bit); `opts.ssp` must be
/// the image's SSP.
pub struct Runner {
    image: Arc<Image>,
    system: Option<System>,
}

impl Runner {
    pub fn new(image: Arc<Image>) -> Runner {
        Runner {
            image,
            system: None,
        }
    }

    pub fn run(&mut self, opts: &RunOptions) -> Result<(Summary, Vec<Vec<f64>>), Error> {
        validate(opts)?;
        let started = Instant::now();
        let reset = match self.system.as_mut() {
            Some(system) => system.restart(opts),
            None => Err(None),
        };
        match reset {
            Ok(()) => {}
            Err(Some(e)) => return Err(e),
            Err(None) => {
                // No system yet, or one whose instances refused the reset: a new one.
                self.system = None;
                self.system = Some(System::from_image(&self.image, opts)?);
            }
        }
        let system = self.system.as_mut().expect("a system was set up above");
        run_loaded(system, opts, started)
    }

    /// Drops the instances (after a run that panicked: they cannot be trusted).
    pub fn discard(&mut self) {
        self.system = None;
    }
}
