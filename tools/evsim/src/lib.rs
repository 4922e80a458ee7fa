//! evsim: packages the project's FMUs and runs them as a system through the FMI C ABI.

pub mod check;
pub mod cli;
pub mod contract;
pub mod fmu;
pub mod list;
pub mod md;
pub mod package;
pub mod quantity;
pub mod runner;
pub mod ssp;
pub mod study_stub;
pub mod suggest;
pub mod swap;
pub mod sweep;
pub mod trip;
pub mod verdict;
