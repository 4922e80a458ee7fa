//! evsim: packages the project's FMUs and runs them as a system through the FMI C ABI.

pub mod fmu;
pub mod md;
pub mod package;
pub mod runner;
pub mod ssp;
pub mod sweep;
pub mod trip;
pub mod verdict;
