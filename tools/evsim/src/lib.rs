//! evsim: packages the project's FMUs and runs them as a system through the FMI C ABI.
//!
//! The native master: [`system`] loads an SSP and steps it, [`state`] snapshots it,
//! [`study`] defines the Mamba study and runs it, [`output`] writes a run's files;
//! [`mamba`] is the Mamba system that [`ssp`] writes into Mamba.ssp.

pub mod behaviour;
pub mod check;
pub mod cli;
pub mod contract;
pub mod datasheet;
pub mod error;
pub mod experiment;
pub mod image;
pub mod importer;
pub mod list;
pub mod mamba;
pub mod matcher;
pub mod output;
pub mod package;
pub mod proposal;
pub mod quantity;
pub mod runner;
pub mod scratch;
pub mod ssp;
pub mod state;
pub mod study;
pub mod suggest;
pub mod swap;
pub mod sweep;
pub mod system;
pub mod trip;
pub mod verdict;

pub use error::Error;
